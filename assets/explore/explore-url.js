// flapscape explore: the view in the URL's hash, so a reloaded or shared
// link shows the same map. Pure text <-> object; explore.js checks the
// values against the store and says what it could not use.
//
//   #field=reduced/authority&x=freq&y=k0&at.kappa=0.45&cmin=-2&cmax=2&samples=0
//
// field, x, y: names; at.<axis>: that axis's value (a number or a label);
// cmin, cmax: colour limits in the field's unit (absent: automatic);
// samples=0: the simulated-points overlay of a refined store switched off.
(function () {
  "use strict";
  const KEYS = ["field", "x", "y", "cmin", "cmax", "samples"];

  // The hash as {field, x, y, at: {axis: text}, cmin, cmax, samples, unknown: [key]};
  // every value is the text as written (or absent).
  function parse(hash) {
    const out = { at: {}, unknown: [] };
    const text = String(hash || "").replace(/^#/, "");
    if (!text) return out;
    for (const [k, v] of new URLSearchParams(text)) {
      if (k.startsWith("at.") && k.length > 3) out.at[k.slice(3)] = v;
      else if (KEYS.includes(k)) out[k] = v;
      else out.unknown.push(k);
    }
    return out;
  }

  // The hash of a view {field, x, y, at: {axis: value}, cmin, cmax, samples}.
  function format(view) {
    const q = new URLSearchParams();
    q.set("field", view.field);
    if (view.x) q.set("x", view.x);
    if (view.y) q.set("y", view.y);
    for (const [k, v] of Object.entries(view.at || {})) q.set("at." + k, String(v));
    if (typeof view.cmin === "number") q.set("cmin", String(view.cmin));
    if (typeof view.cmax === "number") q.set("cmax", String(view.cmax));
    if (view.samples === false) q.set("samples", "0");
    // "/" is safe in a fragment and keeps field names readable.
    return "#" + q.toString().replace(/%2F/g, "/");
  }

  window.flapscapeUrl = { parse, format };
})();
