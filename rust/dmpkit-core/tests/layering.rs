//! The core's modules form a stack: `lib.rs` declares them from the leaves up, and each module
//! uses only modules declared before it (so there is no import cycle, and a reader can climb
//! the stack one way). Comments (doc links) and test modules are not imports.

use std::collections::HashMap;
use std::path::Path;

/// The module names `lib.rs` declares, in order.
fn declared(lib: &str) -> Vec<String> {
    lib.lines()
        .map(str::trim)
        .filter_map(|l| {
            l.strip_prefix("pub mod ")
                .or_else(|| l.strip_prefix("mod "))
                .and_then(|r| r.strip_suffix(';'))
        })
        .map(str::to_owned)
        .collect()
}

/// The source without comments and without its `#[cfg(test)]` module.
fn code(src: &str) -> String {
    let body = src.split("#[cfg(test)]\nmod tests").next().unwrap_or(src);
    body.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The crate modules `src` refers to as `crate::name`.
fn uses(src: &str, modules: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for (i, _) in src.match_indices("crate::") {
        let rest = &src[i + "crate::".len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if modules.contains(&name) && !out.contains(&name) {
            out.push(name);
        }
    }
    // grouped imports: `use crate::{a, b::c}`
    for (i, _) in src.match_indices("crate::{") {
        let group = &src[i + "crate::{".len()..];
        let group = &group[..group.find(';').unwrap_or(group.len())];
        for part in group.split([',', '{', '}']) {
            let name = part.trim().split("::").next().unwrap_or("").to_owned();
            if modules.contains(&name) && !out.contains(&name) {
                out.push(name);
            }
        }
    }
    out
}

#[test]
fn each_module_uses_only_modules_below_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let order = declared(&lib);
    assert!(order.len() > 20, "lib.rs declares {order:?}");
    let rank: HashMap<&str, usize> = order
        .iter()
        .enumerate()
        .map(|(i, m)| (m.as_str(), i))
        .collect();
    let mut wrong = Vec::new();
    for m in &order {
        let text = std::fs::read_to_string(src.join(format!("{m}.rs")))
            .unwrap_or_else(|e| panic!("{m}.rs: {e}"));
        for used in uses(&code(&text), &order) {
            if used != *m && rank[used.as_str()] > rank[m.as_str()] {
                wrong.push(format!("{m} uses {used}, declared after it"));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // every source file is declared
    for entry in std::fs::read_dir(&src).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if let Some(m) = name.strip_suffix(".rs") {
            assert!(
                m == "lib" || rank.contains_key(m),
                "{name} is not in lib.rs"
            );
        }
    }
}
