//! The library's house, drawn from its own imports: every path in `src/` that names a
//! module of the crate (`use crate::…`, `super::…`, a path in an expression, a type or
//! a macro's arguments, tests included) is an arrow from the file it is written in to
//! the file of the module it names. The house must have no circle between the parts of
//! any module (its child modules, each with everything inside it; a module's own file is
//! the interface its children share, and may use them), and the experiment
//! file and what is built on it (`config`, `controller`, `run`, `sweep`, `checkpoint`)
//! must be out of reach of the problems, networks and algorithms.

use proc_macro2::{TokenStream, TokenTree};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use syn::visit::Visit;

/// A module of the crate by its path from the root: `["problems", "car_racing"]`.
type Module = Vec<String>;

/// Every file module of `src/`, with its file.
fn modules(src: &Path) -> BTreeMap<Module, PathBuf> {
    let mut found = BTreeMap::new();
    let mut folders = vec![src.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                folders.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let relative = path.strip_prefix(src).unwrap().with_extension("");
                let mut module: Module = relative
                    .iter()
                    .map(|s| s.to_string_lossy().into_owned())
                    .collect();
                if matches!(module.last().map(String::as_str), Some("mod" | "lib")) {
                    module.pop();
                }
                found.insert(module, path);
            }
        }
    }
    found
}

/// Collects the crate-relative paths written in one file, resolved against the module
/// each is written in (the file's, or an inline module inside it).
struct Paths<'a> {
    /// Every module of the crate, for the paths that start at a child module.
    modules: &'a BTreeMap<Module, PathBuf>,
    /// The module the visitor is in.
    here: Module,
    /// Each path, made absolute from the crate's root.
    found: Vec<Module>,
}

impl Paths<'_> {
    /// Records `segments` (as written) if it starts at `crate`, `self`, `super` or a
    /// child module of the one it is written in.
    fn record(&mut self, segments: &[String]) {
        let Some(first) = segments.first() else {
            return;
        };
        let (mut base, mut rest) = match first.as_str() {
            "crate" => (Vec::new(), &segments[1..]),
            "self" => (self.here.clone(), &segments[1..]),
            "super" => (self.here.clone(), segments),
            child => {
                let mut module = self.here.clone();
                module.push(child.to_string());
                if !self.modules.contains_key(&module) {
                    return;
                }
                (self.here.clone(), segments)
            }
        };
        while rest.first().is_some_and(|s| s == "super") {
            base.pop();
            rest = &rest[1..];
        }
        base.extend(rest.iter().cloned());
        self.found.push(base);
    }

    /// Every path of a `use` tree.
    fn use_tree(&mut self, prefix: &mut Vec<String>, tree: &syn::UseTree) {
        match tree {
            syn::UseTree::Path(p) => {
                prefix.push(p.ident.to_string());
                self.use_tree(prefix, &p.tree);
                prefix.pop();
            }
            syn::UseTree::Name(n) => {
                prefix.push(n.ident.to_string());
                self.record(prefix);
                prefix.pop();
            }
            syn::UseTree::Rename(r) => {
                prefix.push(r.ident.to_string());
                self.record(prefix);
                prefix.pop();
            }
            syn::UseTree::Glob(_) => self.record(prefix),
            syn::UseTree::Group(g) => {
                for tree in &g.items {
                    self.use_tree(prefix, tree);
                }
            }
        }
    }

    /// The paths inside a macro's arguments, which syn leaves as tokens: every run of
    /// identifiers joined by `::`.
    fn tokens(&mut self, tokens: TokenStream) {
        let mut run: Vec<String> = Vec::new();
        let mut colons = 0;
        for token in tokens {
            match token {
                TokenTree::Ident(ident) => {
                    let name = ident.to_string();
                    if colons == 2 && !run.is_empty() {
                        run.push(name);
                    } else {
                        self.record(&run);
                        run = vec![name];
                    }
                    colons = 0;
                }
                TokenTree::Punct(p) if p.as_char() == ':' && !run.is_empty() => colons += 1,
                TokenTree::Group(group) => {
                    self.record(&run);
                    run.clear();
                    self.tokens(group.stream());
                }
                _ => {
                    self.record(&run);
                    run.clear();
                    colons = 0;
                }
            }
        }
        self.record(&run);
    }
}

impl<'ast> Visit<'ast> for Paths<'_> {
    fn visit_item_mod(&mut self, item: &'ast syn::ItemMod) {
        self.here.push(item.ident.to_string());
        syn::visit::visit_item_mod(self, item);
        self.here.pop();
    }

    fn visit_item_use(&mut self, item: &'ast syn::ItemUse) {
        self.use_tree(&mut Vec::new(), &item.tree);
    }

    fn visit_path(&mut self, path: &'ast syn::Path) {
        let segments: Vec<String> = path.segments.iter().map(|s| s.ident.to_string()).collect();
        self.record(&segments);
        syn::visit::visit_path(self, path);
    }

    fn visit_macro(&mut self, mac: &'ast syn::Macro) {
        self.tokens(mac.tokens.clone());
        syn::visit::visit_macro(self, mac);
    }
}

/// The arrows between file modules: each file to the files of the modules it names (the
/// longest prefix of each path that is a file module), itself left out.
fn arrows(src: &Path) -> BTreeMap<Module, BTreeSet<Module>> {
    let modules = modules(src);
    let mut arrows = BTreeMap::new();
    for (module, file) in &modules {
        let text = std::fs::read_to_string(file).unwrap();
        let syntax = syn::parse_file(&text).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let mut paths = Paths {
            modules: &modules,
            here: module.clone(),
            found: Vec::new(),
        };
        paths.visit_file(&syntax);
        let targets: BTreeSet<Module> = paths
            .found
            .iter()
            .filter_map(|path| {
                (0..=path.len())
                    .rev()
                    .map(|n| path[..n].to_vec())
                    .find(|prefix| modules.contains_key(prefix))
            })
            .filter(|target| target != module)
            .collect();
        arrows.insert(module.clone(), targets);
    }
    arrows
}

fn name(module: &Module) -> String {
    if module.is_empty() {
        "lib".into()
    } else {
        module.join("::")
    }
}

/// A circle of arrows, if there is one, as the modules along it.
fn circle(arrows: &BTreeMap<Module, BTreeSet<Module>>) -> Option<Vec<Module>> {
    #[derive(Clone, Copy, PartialEq)]
    enum State {
        Open,
        Done,
    }
    fn walk(
        at: &Module,
        arrows: &BTreeMap<Module, BTreeSet<Module>>,
        state: &mut BTreeMap<Module, State>,
        trail: &mut Vec<Module>,
    ) -> Option<Vec<Module>> {
        state.insert(at.clone(), State::Open);
        trail.push(at.clone());
        for next in arrows.get(at).into_iter().flatten() {
            match state.get(next) {
                Some(State::Open) => {
                    let start = trail.iter().position(|m| m == next).unwrap();
                    let mut found = trail[start..].to_vec();
                    found.push(next.clone());
                    return Some(found);
                }
                Some(State::Done) => {}
                None => {
                    if let Some(found) = walk(next, arrows, state, trail) {
                        return Some(found);
                    }
                }
            }
        }
        trail.pop();
        state.insert(at.clone(), State::Done);
        None
    }
    let mut state = BTreeMap::new();
    for module in arrows.keys() {
        if !state.contains_key(module)
            && let Some(found) = walk(module, arrows, &mut state, &mut Vec::new())
        {
            return Some(found);
        }
    }
    None
}

/// The arrows between the parts of each module that has parts (the crate's root
/// included): its children, each standing for everything inside it.
fn levels(
    arrows: &BTreeMap<Module, BTreeSet<Module>>,
) -> BTreeMap<Module, BTreeMap<Module, BTreeSet<Module>>> {
    let mut levels: BTreeMap<Module, BTreeMap<Module, BTreeSet<Module>>> = BTreeMap::new();
    for (from, targets) in arrows {
        for to in targets {
            // The deepest module holding both, and the parts of it they are in.
            let common = from.iter().zip(to).take_while(|(a, b)| a == b).count();
            if common < from.len() && common < to.len() {
                levels
                    .entry(from[..common].to_vec())
                    .or_default()
                    .entry(from[..=common].to_vec())
                    .or_default()
                    .insert(to[..=common].to_vec());
            }
        }
    }
    levels
}

/// Every module reachable from `from` along the arrows.
fn reachable(from: &Module, arrows: &BTreeMap<Module, BTreeSet<Module>>) -> BTreeSet<Module> {
    let mut seen = BTreeSet::new();
    let mut todo = vec![from.clone()];
    while let Some(module) = todo.pop() {
        for next in arrows.get(&module).into_iter().flatten() {
            if seen.insert(next.clone()) {
                todo.push(next.clone());
            }
        }
    }
    seen
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

#[test]
fn the_library_has_no_circle_of_imports() {
    let arrows = arrows(&src());
    assert!(arrows.len() > 40, "{} modules found", arrows.len());
    let levels = levels(&arrows);
    assert!(levels.len() >= 5, "{} modules with parts", levels.len());
    for (module, parts) in &levels {
        if let Some(found) = circle(parts) {
            let drawn: Vec<String> = found.iter().map(name).collect();
            panic!(
                "a circle of imports in {}: {}",
                name(module),
                drawn.join(" → ")
            );
        }
    }
}

#[test]
fn the_problems_networks_and_algorithms_know_nothing_of_the_experiment_file() {
    let arrows = arrows(&src());
    let above = ["config", "controller", "run", "sweep", "checkpoint"];
    let below = arrows.keys().filter(|m| {
        matches!(
            m.first().map(String::as_str),
            Some("problems" | "net" | "neat" | "optim" | "lanes" | "search" | "body")
        )
    });
    let mut checked = 0;
    for module in below {
        checked += 1;
        let reached: Vec<String> = reachable(module, &arrows)
            .iter()
            .filter(|m| m.first().is_some_and(|top| above.contains(&top.as_str())))
            .map(name)
            .collect();
        assert!(
            reached.is_empty(),
            "{} reaches {}",
            name(module),
            reached.join(", ")
        );
    }
    assert!(checked > 20, "{checked} modules checked");
}

/// The checks themselves see what they must: a circle where there is one, an arrow
/// from an inline module's `super`, and the paths inside a macro.
#[test]
fn the_drawing_sees_circles_and_every_kind_of_path() {
    let folder = tempfile::tempdir().unwrap();
    let src = folder.path();
    std::fs::create_dir(src.join("a")).unwrap();
    std::fs::write(src.join("lib.rs"), "pub mod a;\npub mod b;\npub mod c;\n").unwrap();
    std::fs::write(
        src.join("a/mod.rs"),
        "pub mod x;\nmod y;\nmod z;\nuse y as _;\n#[cfg(test)]\nmod tests { use super::super::b::B; }\n",
    )
    .unwrap();
    std::fs::write(src.join("a/x.rs"), "fn f() { crate::c::g(); }\n").unwrap();
    std::fs::write(src.join("a/y.rs"), "fn f() { x::f() }\n").unwrap();
    std::fs::write(src.join("a/z.rs"), "use y::f;\n").unwrap();
    std::fs::write(
        src.join("b.rs"),
        "pub struct B;\nfn f() { assert!(crate::c::g()); }\n",
    )
    .unwrap();
    std::fs::write(src.join("c.rs"), "pub fn g() -> bool { true }\n").unwrap();
    let module = |m: &str| m.split("::").map(String::from).collect::<Module>();
    let found = arrows(src);
    assert_eq!(
        found[&module("a")],
        BTreeSet::from([module("b"), module("a::y")])
    );
    // A bare path is another module's only if it starts at a child of its own.
    assert_eq!(found[&module("a::y")], BTreeSet::new());
    assert_eq!(found[&module("a::z")], BTreeSet::new());
    assert_eq!(found[&module("a::x")], BTreeSet::from([module("c")]));
    assert_eq!(found[&module("b")], BTreeSet::from([module("c")]));
    let parts = levels(&found);
    assert!(parts.values().all(|level| circle(level).is_none()));
    // A module and its own parts may use each other.
    assert!(!parts.contains_key(&module("a")));
    // Everything inside `a` is `a` to its siblings: c → a::x and a::x → c are a circle.
    std::fs::write(src.join("c.rs"), "use crate::a::x;\npub fn g() {}\n").unwrap();
    let parts = levels(&arrows(src));
    let drawn: Vec<String> = circle(&parts[&Vec::new()])
        .unwrap()
        .iter()
        .map(name)
        .collect();
    assert_eq!(drawn, ["a", "b", "c", "a"]);
}
