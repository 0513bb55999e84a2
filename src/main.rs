fn main() {
    // Mesa's Vulkan drivers print "error: XDG_RUNTIME_DIR is invalid or not
    // set" on headless machines while probing for a Wayland display. A
    // compute-only tool has no display: point the variable at the temporary
    // directory so that probe fails quietly. (Single-threaded here.)
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    // CI sets FLAPSCAPE_PANIC_DIR: a panic anywhere (exit 101) leaves a file
    // there, and `.ci/no-panics.sh` fails the build if any run left one,
    // whatever exit status the test that ran it expected.
    if let Some(dir) = std::env::var_os("FLAPSCAPE_PANIC_DIR") {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let args: Vec<String> = std::env::args().collect();
            let file = std::path::Path::new(&dir).join(format!("panic-{}.txt", std::process::id()));
            let _ = std::fs::write(file, format!("{info}\nargs: {args:?}\n"));
            previous(info);
        }));
    }
    if let Err(e) = flapscape::cli::run() {
        eprintln!("flapscape: error: {}", flapscape::cli::error_message(&e));
        std::process::exit(flapscape::cli::exit_code(&e));
    }
}
