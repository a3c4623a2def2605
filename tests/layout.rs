//! The source's layout: no import cycle between the folders (and top-level files) of src/,
//! nor between campaign/'s definition, execution and analysis. A module names another by
//! `crate::<name>` (or `crate::campaign::<name>`); comments are left out.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every .rs file under `dir`.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).expect("a source folder").flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(rust_files(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out
}

/// The code of a file without its `//` comments (doc comments name modules freely).
fn code(p: &Path) -> String {
    std::fs::read_to_string(p)
        .expect("a source file")
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The modules under `root` (its folders and files, `skip` left out) and which of them each
/// names with the path prefix `prefix`.
fn imports(root: &Path, prefix: &str, skip: &[&str]) -> BTreeMap<String, BTreeSet<String>> {
    let mut units: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
    for e in std::fs::read_dir(root).expect("src").flatten() {
        let p = e.path();
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        if skip.contains(&name.as_str()) {
            continue;
        }
        if p.is_dir() {
            units.insert(name, rust_files(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            units.entry(name).or_default().push(p);
        }
    }
    let names: BTreeSet<String> = units.keys().cloned().collect();
    units
        .iter()
        .map(|(name, files)| {
            let mut to = BTreeSet::new();
            for f in files {
                let c = code(f);
                for part in c.split(prefix).skip(1) {
                    let target: String = part
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if names.contains(&target) && &target != name {
                        to.insert(target);
                    }
                }
            }
            (name.clone(), to)
        })
        .collect()
}

/// A cycle of the graph, if it has one (depth-first search for a back edge).
fn cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        g: &BTreeMap<String, BTreeSet<String>>,
        v: &str,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == v) {
            let mut c = path[i..].to_vec();
            c.push(v.to_string());
            return Some(c);
        }
        if done.contains(v) {
            return None;
        }
        path.push(v.to_string());
        for w in g.get(v).into_iter().flatten() {
            if let Some(c) = visit(g, w, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(v.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for v in g.keys() {
        if let Some(c) = visit(g, v, &mut Vec::new(), &mut done) {
            return Some(c);
        }
    }
    None
}

#[test]
fn the_folders_of_src_import_one_way() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let top = imports(&src, "crate::", &["lib", "main"]);
    assert!(top.len() > 10, "{top:?}");
    assert_eq!(cycle(&top), None, "an import cycle between src/'s folders");
    let campaign = imports(&src.join("campaign"), "crate::campaign::", &["mod"]);
    assert!(campaign.contains_key("execution") && campaign.contains_key("analysis"));
    assert_eq!(
        cycle(&campaign),
        None,
        "an import cycle inside src/campaign"
    );
}

/// The check finds a cycle where there is one.
#[test]
fn a_cycle_is_found() {
    let g: BTreeMap<String, BTreeSet<String>> = [("a", "b"), ("b", "c"), ("c", "a")]
        .iter()
        .map(|(x, y)| (x.to_string(), BTreeSet::from([y.to_string()])))
        .collect();
    assert_eq!(cycle(&g).map(|c| c.len()), Some(4));
    let mut g = g;
    g.get_mut("c").unwrap().clear();
    assert_eq!(cycle(&g), None);
}
