//! No import cycles between modules: every `use crate::…`, `use super::…`, `use self::…`
//! and every path written out in code (`crate::color::luminance(…)`) in the library's and the
//! binary's sources is an edge from the module of the file to the module it names. Edges
//! are lifted to the level where the two meet: `render/batch/lanes.rs` using
//! `crate::render::bsdf::Bsdf` is the edge `batch → bsdf` among the children of `render`, and
//! `crate::render::path` using `crate::meter` is `render → meter` among the crate's. A
//! module's own file (`mod.rs`, `lib.rs`) is a node beside its children (`render/(self)`):
//! a child that uses an item of its parent's file while that file uses the child is a cycle.
//! Test code (`#[cfg(test)]` items and the files of `#[cfg(test)] mod …;`) is not counted:
//! a test may reach anywhere.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module path from the crate root, e.g. `["render", "batch"]` (empty: the root).
type ModPath = Vec<String>;

/// Where an edge comes from, for the failure message.
#[derive(Clone, Debug)]
struct Site {
    file: String,
    line: usize,
    path: String,
}

#[test]
fn no_import_cycles_between_modules() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut report = Vec::new();
    let mut summary = Vec::new();
    for (name, dir, root_file) in [
        ("library", root.join("src"), "lib.rs"),
        ("binary", root.join("src/bin/tonemeter"), "main.rs"),
    ] {
        let files = crate_files(&dir, root_file);
        assert!(
            files.len() > 3,
            "{name}: only {} files under {}",
            files.len(),
            dir.display()
        );
        let (cycles, n_edges) = check_crate(&dir, &files);
        summary.push(format!(
            "{name}: {} modules, {n_edges} module edges",
            files.len()
        ));
        for c in cycles {
            report.push(format!("{name}: {}", c.message));
        }
    }
    println!("{}", summary.join("; "));
    assert!(report.is_empty(), "import cycles:\n{}", report.join("\n"));
}

/// The checker on a made-up crate: a cycle through `use super::…` and a path written in
/// code, two levels down, is found; edges from comments, strings and test code are not.
#[test]
fn finds_a_cycle_and_ignores_comments_strings_and_tests() {
    let dir = std::env::temp_dir().join(format!("tonemeter_module_cycles_{}", std::process::id()));
    let write = |rel: &str, text: &str| {
        let p = dir.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    };
    write("lib.rs", "pub mod a;\npub mod b;\n");
    write("a/mod.rs", "pub mod x;\npub mod y;\n");
    write("a/x.rs", "use super::y::Y;\npub struct X;\n");
    write(
        "a/y.rs",
        "pub struct Y;\nfn f() { let _ = crate::a::x::X; }\n",
    );
    // b → a is an edge, but a → b only in a comment, a string and a test: no cycle.
    write("b.rs", "use crate::a::x::X;\n");
    write(
        "a/z.rs",
        "// crate::b\nconst S: &str = \"crate::b::B\";\n#[cfg(test)]\nmod tests {\n    use crate::b;\n}\n",
    );
    let files = crate_files(&dir, "lib.rs");
    let (cycles, n_edges) = check_crate(&dir, &files);
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(n_edges, 3, "x → y, y → x, b → a");
    assert_eq!(
        cycles.len(),
        1,
        "{:?}",
        cycles.iter().map(|c| &c.message).collect::<Vec<_>>()
    );
    assert_eq!(
        (cycles[0].at.as_str(), cycles[0].members.clone()),
        ("crate::a", vec!["x".to_string(), "y".to_string()])
    );
    assert!(
        cycles[0].message.contains("a/x.rs:1 `super::y::Y`"),
        "{}",
        cycles[0].message
    );
}

/// One cycle: the level it is at (`crate`, `crate::render`), its modules (sorted) and a
/// message naming one edge of it per step.
struct Cycle {
    at: String,
    members: Vec<String>,
    message: String,
}

/// Every module file of the crate rooted at `dir/root_file`, by module path (files of
/// `src/bin` belong to the binary, not the library).
fn crate_files(dir: &Path, root_file: &str) -> BTreeMap<ModPath, PathBuf> {
    let mut out = BTreeMap::new();
    out.insert(Vec::new(), dir.join(root_file));
    let mut stack = vec![(dir.to_path_buf(), Vec::<String>::new())];
    while let Some((d, prefix)) = stack.pop() {
        let mut entries: Vec<_> = std::fs::read_dir(&d)
            .unwrap_or_else(|e| panic!("{}: {e}", d.display()))
            .map(|e| e.expect("directory entry").path())
            .collect();
        entries.sort();
        for p in entries {
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            if p.is_dir() {
                if !(prefix.is_empty() && name == "bin") {
                    let mut m = prefix.clone();
                    m.push(name);
                    stack.push((p, m));
                }
            } else if let Some(stem) = name.strip_suffix(".rs") {
                if prefix.is_empty() && (stem == "lib" || stem == "main") {
                    continue;
                }
                let mut m = prefix.clone();
                if stem != "mod" {
                    m.push(stem.to_string());
                }
                out.insert(m, p);
            }
        }
    }
    out
}

/// The cycles of one crate and the number of distinct module edges.
fn check_crate(dir: &Path, files: &BTreeMap<ModPath, PathBuf>) -> (Vec<Cycle>, usize) {
    let modules: BTreeSet<ModPath> = files.keys().cloned().collect();
    // Files that are test modules (`#[cfg(test)] mod tests;`) are skipped whole.
    let mut test_files = BTreeSet::new();
    let mut sources = BTreeMap::new();
    for (m, p) in files {
        let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let (code, test_mods) = strip_tests(&blank_comments_and_literals(&text));
        for t in test_mods {
            let mut c = m.clone();
            c.push(t);
            test_files.insert(c);
        }
        sources.insert(m.clone(), code);
    }
    // Edges by level: parent module → (from child, to child) → where.
    let mut levels: BTreeMap<ModPath, BTreeMap<(String, String), Site>> = BTreeMap::new();
    for (m, code) in &sources {
        if test_files.iter().any(|t| m.starts_with(t)) {
            continue;
        }
        let rel = files[m].strip_prefix(dir).unwrap().display().to_string();
        for (line, path) in module_paths(code) {
            let Some(target) = resolve(m, &path, &modules) else {
                continue;
            };
            let Some((level, from, to)) = lift(m, &target) else {
                continue;
            };
            levels
                .entry(level)
                .or_default()
                .entry((from, to))
                .or_insert(Site {
                    file: rel.clone(),
                    line,
                    path: path.join("::"),
                });
        }
    }
    let n_edges = levels.values().map(BTreeMap::len).sum();
    let mut cycles = Vec::new();
    for (level, edges) in &levels {
        for (members, cycle) in find_cycles(edges) {
            let at = if level.is_empty() {
                "crate".to_string()
            } else {
                format!("crate::{}", level.join("::"))
            };
            let steps: Vec<String> = cycle
                .windows(2)
                .map(|w| {
                    let s = &edges[&(w[0].clone(), w[1].clone())];
                    format!("{} → {} ({}:{} `{}`)", w[0], w[1], s.file, s.line, s.path)
                })
                .collect();
            let message = format!(
                "among the modules of {at}, {{{}}} depend on each other, e.g. {}",
                members.join(", "),
                steps.join(", ")
            );
            cycles.push(Cycle {
                at,
                members,
                message,
            });
        }
    }
    (cycles, n_edges)
}

/// The node of a module's own file among its children.
const SELF: &str = "(self)";

/// The edge `from → to` at the level where modules `m` and `target` meet (None: the same).
fn lift(m: &ModPath, target: &ModPath) -> Option<(ModPath, String, String)> {
    let common = m.iter().zip(target).take_while(|(a, b)| a == b).count();
    let level = m[..common].to_vec();
    let from = m.get(common).cloned().unwrap_or_else(|| SELF.to_string());
    let to = target
        .get(common)
        .cloned()
        .unwrap_or_else(|| SELF.to_string());
    (from != to).then_some((level, from, to))
}

/// The module that `path` (as written in module `m`) names: the deepest module along it.
/// None for paths outside the crate (`std::…`, `glam::…`).
fn resolve(m: &ModPath, path: &[String], modules: &BTreeSet<ModPath>) -> Option<ModPath> {
    let mut at: ModPath = match path.first()?.as_str() {
        "crate" => Vec::new(),
        "self" | "super" => m.clone(),
        _ => return None,
    };
    let mut rest = &path[1..];
    if path[0] == "super" {
        at.pop();
    }
    while let Some(seg) = rest.first() {
        if seg == "super" {
            at.pop();
        } else if seg != "self" {
            break;
        }
        rest = &rest[1..];
    }
    for seg in rest {
        let mut next = at.clone();
        next.push(seg.clone());
        if !modules.contains(&next) {
            break;
        }
        at = next;
    }
    Some(at)
}

/// Every path that starts at `crate`, `super` or `self` with its line: each leaf of a `use`
/// tree, and each `crate::a::b` written in code.
fn module_paths(code: &str) -> Vec<(usize, Vec<String>)> {
    let toks = tokens(code);
    let mut out = Vec::new();
    let mut i = 0;
    while i < toks.len() {
        let (line, t) = (toks[i].0, toks[i].1.as_str());
        if t == "use" {
            let mut leaves = Vec::new();
            i = use_tree(&toks, i + 1, Vec::new(), &mut leaves);
            out.extend(leaves.into_iter().map(|p| (line, p)));
            continue;
        }
        let starts = matches!(t, "crate" | "super" | "self")
            && toks.get(i + 1).is_some_and(|n| n.1 == "::")
            && (i == 0 || toks[i - 1].1 != "::");
        if starts {
            let mut path = vec![t.to_string()];
            let mut j = i + 1;
            while toks.get(j).is_some_and(|n| n.1 == "::")
                && toks.get(j + 1).is_some_and(|n| is_ident(&n.1))
            {
                path.push(toks[j + 1].1.clone());
                j += 2;
            }
            out.push((line, path));
            i = j;
            continue;
        }
        i += 1;
    }
    out
}

/// Parse the `use` tree at `toks[i..]` under `prefix`, pushing each leaf path; returns the
/// index after it (after the `;` at the top level).
fn use_tree(
    toks: &[(usize, String)],
    mut i: usize,
    mut prefix: Vec<String>,
    leaves: &mut Vec<Vec<String>>,
) -> usize {
    loop {
        let Some((_, t)) = toks.get(i) else {
            return i;
        };
        match t.as_str() {
            "::" => i += 1,
            "{" => {
                i += 1;
                loop {
                    i = use_tree(toks, i, prefix.clone(), leaves);
                    match toks.get(i).map(|t| t.1.as_str()) {
                        Some(",") => i += 1,
                        Some("}") => {
                            i += 1;
                            break;
                        }
                        _ => return i,
                    }
                    if toks.get(i).is_some_and(|t| t.1 == "}") {
                        i += 1;
                        break;
                    }
                }
                return skip_to_end(toks, i);
            }
            "*" => {
                leaves.push(prefix);
                return skip_to_end(toks, i + 1);
            }
            "as" => {
                leaves.push(prefix);
                return skip_to_end(toks, i + 2);
            }
            "," | "}" | ";" => {
                if !prefix.is_empty() {
                    leaves.push(prefix);
                }
                return if t == ";" { i + 1 } else { i };
            }
            _ if is_ident(t) => {
                prefix.push(t.clone());
                i += 1;
            }
            _ => return i + 1,
        }
    }
}

/// After a finished subtree: at a `,` or `}` (left for the caller), or past the `;`.
fn skip_to_end(toks: &[(usize, String)], i: usize) -> usize {
    match toks.get(i).map(|t| t.1.as_str()) {
        Some(";") => i + 1,
        _ => i,
    }
}

fn is_ident(t: &str) -> bool {
    t.chars()
        .next()
        .is_some_and(|c| c.is_alphabetic() || c == '_')
        && t.chars().all(|c| c.is_alphanumeric() || c == '_')
}

/// Identifiers, `::` and single punctuation characters, with their lines.
fn tokens(code: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut line = 1;
    let mut chars = code.char_indices().peekable();
    while let Some((k, c)) = chars.next() {
        if c == '\n' {
            line += 1;
        } else if c.is_alphanumeric() || c == '_' {
            let mut end = k + c.len_utf8();
            while let Some(&(j, d)) = chars.peek() {
                if !(d.is_alphanumeric() || d == '_') {
                    break;
                }
                end = j + d.len_utf8();
                chars.next();
            }
            out.push((line, code[k..end].to_string()));
        } else if c == ':' && chars.peek().is_some_and(|&(_, d)| d == ':') {
            chars.next();
            out.push((line, "::".to_string()));
        } else if !c.is_whitespace() {
            out.push((line, c.to_string()));
        }
    }
    out
}

/// `code` without the items under `#[cfg(test)]`, and the names of the modules declared
/// there as separate files (`#[cfg(test)] mod tests;`). Line breaks are kept.
fn strip_tests(code: &str) -> (String, Vec<String>) {
    const ATTR: &str = "#[cfg(test)]";
    let mut out = String::with_capacity(code.len());
    let mut test_mods = Vec::new();
    let mut rest = code;
    while let Some(at) = rest.find(ATTR) {
        out.push_str(&rest[..at]);
        let item = &rest[at..];
        // The item ends at its first `;` outside braces, or with its outermost block.
        let mut depth = 0usize;
        let mut end = item.len();
        for (k, c) in item.char_indices().skip(ATTR.len()) {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth = depth.saturating_sub(1);
                    if depth == 0 {
                        end = k + 1;
                        break;
                    }
                }
                ';' if depth == 0 => {
                    end = k + 1;
                    break;
                }
                _ => {}
            }
        }
        let skipped = &item[..end];
        let words: Vec<&str> = skipped[ATTR.len()..]
            .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ';'))
            .filter(|w| !w.is_empty())
            .collect();
        if let Some(k) = words.iter().position(|w| *w == "mod") {
            if let Some(name) = words.get(k + 1).and_then(|w| w.strip_suffix(';')) {
                test_mods.push(name.to_string());
            }
        }
        out.extend(skipped.chars().filter(|&c| c == '\n'));
        rest = &item[end..];
    }
    out.push_str(rest);
    (out, test_mods)
}

/// `text` with comments, string and character literals replaced by spaces (line breaks
/// kept), so that neither doc links nor messages count as paths.
fn blank_comments_and_literals(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |out: &mut String, ch: char| out.push(if ch == '\n' { '\n' } else { ' ' });
    let mut i = 0;
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if c[i] == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, c[i]);
                    i += 1;
                }
            }
        } else if c[i] == 'r'
            && (next == Some('"') || next == Some('#'))
            && (i == 0 || !(c[i - 1].is_alphanumeric() || c[i - 1] == '_'))
            && raw_string_hashes(&c, i + 1).is_some()
        {
            let hashes = raw_string_hashes(&c, i + 1).unwrap();
            i += 2 + hashes;
            while i < c.len() {
                if c[i] == '"' && (0..hashes).all(|h| c.get(i + 1 + h) == Some(&'#')) {
                    i += 1 + hashes;
                    break;
                }
                blank(&mut out, c[i]);
                i += 1;
            }
        } else if c[i] == '"' {
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    blank(&mut out, c[i]);
                    i += 1;
                }
                if i < c.len() {
                    blank(&mut out, c[i]);
                    i += 1;
                }
            }
            i += 1;
            out.push(' ');
        } else if c[i] == '\'' {
            // A character literal ('a', '\n', '\u{1F600}'), not a lifetime ('a).
            let close = if next == Some('\\') {
                (i + 2..c.len().min(i + 12)).find(|&j| c[j] == '\'')
            } else {
                (c.get(i + 2) == Some(&'\'')).then_some(i + 2)
            };
            match close {
                Some(j) => {
                    out.push(' ');
                    i = j + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// The number of `#` of a raw string whose `#`s or quote start at `c[i]`.
fn raw_string_hashes(c: &[char], i: usize) -> Option<usize> {
    let n = c[i..].iter().take_while(|&&ch| ch == '#').count();
    (c.get(i + n) == Some(&'"')).then_some(n)
}

/// The strongly connected components with more than one node, each with the shortest cycle
/// through its first node (a closed list of nodes).
fn find_cycles(edges: &BTreeMap<(String, String), Site>) -> Vec<(Vec<String>, Vec<String>)> {
    let mut adj: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (a, b) in edges.keys() {
        adj.entry(a).or_default().push(b);
        adj.entry(b).or_default();
    }
    let reach = |from: &str| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from];
        while let Some(n) = stack.pop() {
            for &m in &adj[n] {
                if seen.insert(m) {
                    stack.push(m);
                }
            }
        }
        seen
    };
    let reachable: BTreeMap<&str, BTreeSet<&str>> = adj.keys().map(|&n| (n, reach(n))).collect();
    let mut done = BTreeSet::new();
    let mut cycles = Vec::new();
    for &n in adj.keys() {
        if done.contains(n) || !reachable[n].contains(n) {
            continue;
        }
        let component: BTreeSet<&str> = reachable[n]
            .iter()
            .copied()
            .filter(|m| reachable[m].contains(n))
            .collect();
        done.extend(component.iter().copied());
        // Breadth-first from n back to n inside the component.
        let mut prev: BTreeMap<&str, &str> = BTreeMap::new();
        let mut queue = std::collections::VecDeque::from([n]);
        'search: while let Some(a) = queue.pop_front() {
            for &b in &adj[a] {
                if !component.contains(b) {
                    continue;
                }
                if b == n {
                    let mut back = vec![a];
                    while *back.last().unwrap() != n {
                        back.push(prev[back.last().unwrap()]);
                    }
                    back.reverse();
                    back.push(n);
                    let mut members: Vec<String> =
                        component.iter().map(|m| m.to_string()).collect();
                    members.sort();
                    cycles.push((members, back.into_iter().map(String::from).collect()));
                    break 'search;
                }
                if !prev.contains_key(b) && b != n {
                    prev.insert(b, a);
                    queue.push_back(b);
                }
            }
        }
    }
    cycles
}
