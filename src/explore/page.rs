//! The page: one HTML file with its style and script inlined, all embedded
//! in the binary (`assets/explore/`). The server's page asks the API for
//! data; the static page (`--html`) carries every array inline and cannot
//! simulate.

use super::data::Explorer;

const HTML: &str = include_str!("../../assets/explore/index.html");
const CSS: &str = include_str!("../../assets/explore/explore.css");
const JS: &str = include_str!("../../assets/explore/explore.js");
/// The view in the URL's hash (parse and format, no state).
const URL_JS: &str = include_str!("../../assets/explore/explore-url.js");

/// Text safe inside an HTML element (title).
fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn assemble(title: &str, data_js: &str) -> String {
    HTML.replace("{{TITLE}}", &escape_html(title))
        .replace("/*{{CSS}}*/", CSS)
        .replace("/*{{URLJS}}*/", URL_JS)
        .replace("/*{{DATA}}*/null", data_js)
        .replace("/*{{JS}}*/", JS)
}

/// The page the server serves at `/`.
pub fn server_page(title: &str) -> String {
    assemble(title, "null")
}

/// A self-contained page with every group's arrays inlined (numbers rounded
/// to f32's 7 digits); hover works, clicking does not simulate.
pub fn static_page(explorer: &Explorer) -> String {
    let data = serde_json::to_string(&explorer.inline_json()).expect("JSON serialises");
    // Inside <script>, "</script>" or "<!--" in a string would end the
    // element: JSON allows "<" to be written as \u003c.
    let data = data.replace('<', "\\u003c");
    assemble(&explorer.title, &data)
}
