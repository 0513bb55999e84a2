//! A sweep's identity: everything that changes its arrays — the axes in
//! order with their values, the base parameters, the numerics, the rigid
//! twins, the backend's arithmetic and the kernel's version — as canonical
//! JSON (keys sorted at every level), and the SHA-256 of that text. Two runs
//! may share a store exactly when their identities are equal.

use serde_json::{json, Map, Value};
use sha2::{Digest, Sha256};

use super::spec::Spec;

/// The version of the kernel that computes the arrays.
pub const KERNEL_VERSION: &str = concat!("flapscape ", env!("CARGO_PKG_VERSION"));

/// The identity's `storage` of a sweep whose arrays are `float32`
/// (through gzip); absent for `float64`.
pub const STORAGE_F32: &str = "float32 gzip";

/// A sweep's identity document and its hash.
#[derive(Clone, Debug, PartialEq)]
pub struct Identity {
    /// Lower-case hex SHA-256 of the canonical document.
    pub hash: String,
    /// The canonical document.
    pub doc: Value,
}

/// `v` with the keys of every object sorted.
pub fn canonical(v: &Value) -> Value {
    match v {
        Value::Object(m) => {
            let mut keys: Vec<&String> = m.keys().collect();
            keys.sort();
            let mut out = Map::new();
            for k in keys {
                out.insert(k.clone(), canonical(&m[k]));
            }
            Value::Object(out)
        }
        Value::Array(a) => Value::Array(a.iter().map(canonical).collect()),
        other => other.clone(),
    }
}

/// Hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

impl Identity {
    /// The identity of `spec` computed with `arithmetic`
    /// ([`crate::engine::Backend::arithmetic`]).
    pub fn of(spec: &Spec, arithmetic: &str) -> Identity {
        let axes: Vec<Value> = spec
            .axes
            .iter()
            .map(|a| {
                json!({
                    "key": a.key,
                    "values": (0..a.len()).map(|i| a.value_json(i)).collect::<Vec<_>>(),
                })
            })
            .collect();
        let doc = json!({
            "format": crate::store::FORMAT,
            "kernel": KERNEL_VERSION,
            "arithmetic": arithmetic,
            "axes": axes,
            "base": serde_json::to_value(spec.base).expect("params serialise"),
            "numerics": serde_json::to_value(spec.numerics).expect("numerics serialise"),
            "authority_ratio": spec.authority_ratio,
        });
        let mut doc = doc;
        // Arrays in f32 are stored as gzip-compressed float32: a store
        // written before that (float64 arrays) is another layout, and an f64
        // sweep's identity is unchanged.
        if crate::store::summary_elem(arithmetic) == crate::store::Elem::F32 {
            doc["storage"] = json!(STORAGE_F32);
        }
        // A refined sweep holds other cells than the uniform one; a
        // uniform sweep's identity is unchanged.
        if let (Some(_), Some(r)) = (&spec.refine, spec.source.get("refine")) {
            doc["refine"] = r.clone();
        }
        Identity::from_doc(doc)
    }

    /// The identity of a document read back from a store.
    pub fn from_doc(doc: Value) -> Identity {
        let doc = canonical(&doc);
        let text = serde_json::to_string(&doc).expect("json serialises");
        Identity {
            hash: sha256_hex(text.as_bytes()),
            doc,
        }
    }

    /// What differs between a stored identity (`self`) and `now`, in words.
    pub fn difference(&self, now: &Identity) -> String {
        let mut out = Vec::new();
        let empty = Map::new();
        let a = self.doc.as_object().unwrap_or(&empty);
        let b = now.doc.as_object().unwrap_or(&empty);
        let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
        keys.sort();
        keys.dedup();
        for k in keys {
            let (x, y) = (a.get(k), b.get(k));
            if x == y {
                continue;
            }
            match (k.as_str(), x, y) {
                ("axes", Some(Value::Array(x)), Some(Value::Array(y))) => {
                    let names = |v: &Vec<Value>| -> Vec<String> {
                        v.iter()
                            .map(|a| a["key"].as_str().unwrap_or("?").to_string())
                            .collect()
                    };
                    let (nx, ny) = (names(x), names(y));
                    if nx != ny {
                        out.push(format!(
                            "axes (in file order): stored [{}], this spec [{}]",
                            nx.join(", "),
                            ny.join(", ")
                        ));
                    } else {
                        for (ax, ay) in x.iter().zip(y) {
                            if ax != ay {
                                out.push(format!(
                                    "values of axis `{}`: stored {}, this spec {}",
                                    ax["key"].as_str().unwrap_or("?"),
                                    ax["values"],
                                    ay["values"]
                                ));
                            }
                        }
                    }
                }
                (_, Some(Value::Object(x)), Some(Value::Object(y))) => {
                    let mut sub: Vec<&String> = x.keys().chain(y.keys()).collect();
                    sub.sort();
                    sub.dedup();
                    for s in sub {
                        if x.get(s) != y.get(s) {
                            out.push(format!(
                                "{k}.{s}: stored {}, this run {}",
                                x.get(s).unwrap_or(&Value::Null),
                                y.get(s).unwrap_or(&Value::Null)
                            ));
                        }
                    }
                }
                _ => out.push(format!(
                    "{k}: stored {}, this run {}",
                    x.unwrap_or(&Value::Null),
                    y.unwrap_or(&Value::Null)
                )),
            }
        }
        if out.is_empty() {
            "the identity hashes differ".to_string()
        } else {
            out.join("; ")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::spec::parse;
    use super::*;

    #[test]
    fn scalar_order_does_not_matter_axis_order_does() {
        let a = parse(r#"{"freq": [100, 200], "kappa": [0.4, 0.6], "mmax": 30}"#).unwrap();
        let b = parse(r#"{"mmax": 30, "freq": [100, 200], "kappa": [0.4, 0.6]}"#).unwrap();
        let c = parse(r#"{"kappa": [0.4, 0.6], "freq": [100, 200], "mmax": 30}"#).unwrap();
        let (ia, ib, ic) = (
            Identity::of(&a, "cpu_f64"),
            Identity::of(&b, "cpu_f64"),
            Identity::of(&c, "cpu_f64"),
        );
        assert_eq!(ia, ib);
        assert_ne!(ia.hash, ic.hash);
        let d = ia.difference(&ic);
        assert!(
            d.contains("stored [freq, kappa], this spec [kappa, freq]"),
            "{d}"
        );
        let f32 = Identity::of(&a, "gpu_f32");
        assert!(
            ia.difference(&f32).contains("arithmetic"),
            "{}",
            ia.difference(&f32)
        );
        let m = parse(r#"{"freq": [100, 200], "kappa": [0.4, 0.6], "mmax": 31}"#).unwrap();
        let dm = ia.difference(&Identity::of(&m, "cpu_f64"));
        assert!(dm.contains("base.mmax"), "{dm}");
        // The stored document hashes to the same identity.
        assert_eq!(Identity::from_doc(ia.doc.clone()), ia);
        assert_eq!(ia.hash.len(), 64);
    }
}
