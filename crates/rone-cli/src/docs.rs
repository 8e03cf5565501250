//! The README and the guide in `docs/` against the code: every relative link resolves
//! (to a file that exists and, with `#anchor`, to one of its headings), and every
//! command shown in a shell code block that starts with `rone` parses as the CLI would
//! parse it.

use super::Cli;
use clap::Parser;
use rone::config::Algorithm;
use std::path::{Path, PathBuf};

/// The README and every chapter of the guide.
fn documents() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut found = vec![root.join("README.md")];
    let mut guide: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("the guide is in docs/")
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.extension().is_some_and(|e| e == "md"))
        .collect();
    guide.sort();
    found.extend(guide);
    found
}

/// A line of a document, with its number (from 1), and whether it is inside a fenced
/// code block of a shell (`sh`, `bash`, `console` or no language).
struct Line<'a> {
    number: usize,
    text: &'a str,
    code: Option<bool>,
}

fn lines(text: &str) -> Vec<Line<'_>> {
    let mut fence: Option<bool> = None;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if let Some(language) = line.trim_start().strip_prefix("```") {
            fence = match fence {
                Some(_) => None,
                None => Some(matches!(language.trim(), "" | "sh" | "bash" | "console")),
            };
            continue;
        }
        out.push(Line {
            number: i + 1,
            text: line,
            code: fence,
        });
    }
    out
}

/// The anchor GitHub gives a heading: lower case, punctuation dropped, spaces as `-`.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of the headings of `text`.
fn anchors(text: &str) -> Vec<String> {
    lines(text)
        .iter()
        .filter(|line| line.code.is_none())
        .filter_map(|line| {
            let heading = line.text.trim_start_matches('#');
            (heading.len() < line.text.len() && heading.starts_with(' ')).then(|| slug(heading))
        })
        .collect()
}

/// The targets of the Markdown links of a line (`[text](target)`), code spans aside.
fn links(line: &str) -> Vec<&str> {
    let mut found = Vec::new();
    let mut in_code = false;
    let bytes = line.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'`' => in_code = !in_code,
            b']' if !in_code && bytes.get(i + 1) == Some(&b'(') => {
                if let Some(end) = line[i + 2..].find(')') {
                    found.push(&line[i + 2..i + 2 + end]);
                    i += 2 + end;
                }
            }
            _ => {}
        }
        i += 1;
    }
    found
}

/// What is wrong with the relative links of the document `path` holding `text`.
fn broken_links(path: &Path, text: &str) -> Vec<String> {
    let mut broken = Vec::new();
    for line in lines(text).iter().filter(|l| l.code.is_none()) {
        for target in links(line.text) {
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            let (file, anchor) = target.split_once('#').unwrap_or((target, ""));
            let resolved = if file.is_empty() {
                path.to_path_buf()
            } else {
                path.parent().unwrap().join(file)
            };
            let at = format!("{}:{}: {target}", path.display(), line.number);
            if !resolved.exists() {
                broken.push(format!("{at}: no such file"));
            } else if !anchor.is_empty() {
                let heads = std::fs::read_to_string(&resolved)
                    .map(|t| anchors(&t))
                    .unwrap_or_default();
                if !heads.iter().any(|h| h == anchor) {
                    broken.push(format!("{at}: no heading #{anchor} in it"));
                }
            }
        }
    }
    broken
}

/// The words of a shell command line as a shell splits them (quotes and backslashes),
/// up to a comment or the end of the first command (`&`, `|`, `;`, a redirection).
fn shell_words(line: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut word: Option<String> = None;
    let mut chars = line.chars();
    let mut quote: Option<char> = None;
    while let Some(c) = chars.next() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some('"'), '\\') => word.get_or_insert_default().extend(chars.next()),
            (Some(_), c) => word.get_or_insert_default().push(c),
            (None, '\'' | '"') => {
                quote = Some(c);
                word.get_or_insert_default();
            }
            (None, '\\') => word.get_or_insert_default().extend(chars.next()),
            (None, '#') if word.is_none() => break,
            (None, '&' | '|' | ';' | '<' | '>') => break,
            (None, c) if c.is_whitespace() => words.extend(word.take()),
            (None, c) => word.get_or_insert_default().push(c),
        }
    }
    words.extend(word);
    words
}

/// The `rone` commands of the shell code blocks of `text` (under `mpirun` or `srun`
/// too), with their line numbers (lines ending in `\` joined to the next).
fn commands(text: &str) -> Vec<(usize, Vec<String>)> {
    let mut found = Vec::new();
    let mut pending: Option<(usize, String)> = None;
    for line in lines(text).iter().filter(|l| l.code == Some(true)) {
        let (number, mut joined) = pending.take().unwrap_or((line.number, String::new()));
        joined.push_str(line.text.trim_start_matches("$ "));
        if let Some(start) = joined.strip_suffix('\\') {
            pending = Some((number, start.to_string()));
            continue;
        }
        let words = shell_words(&joined);
        // `rone …`, or `rone …` under an MPI launcher (`mpirun -np 4 rone …`).
        let launched = words.first().is_some_and(|w| w == "mpirun" || w == "srun");
        let start = if launched {
            words.iter().position(|w| w == "rone")
        } else {
            words.first().is_some_and(|w| w == "rone").then_some(0)
        };
        if let Some(start) = start {
            found.push((number, words[start..].to_vec()));
        }
    }
    found
}

/// Why a command does not parse, if it does not.
fn parse_error(words: &[String]) -> Option<String> {
    Cli::try_parse_from(words).err().map(|e| e.to_string())
}

#[test]
fn every_relative_link_of_the_readme_and_the_guide_resolves() {
    let documents = documents();
    assert!(documents.len() >= 10, "{documents:?}");
    let mut broken = Vec::new();
    let mut checked = 0;
    for path in &documents {
        let text = std::fs::read_to_string(path).unwrap();
        checked += lines(&text)
            .iter()
            .filter(|l| l.code.is_none())
            .map(|l| links(l.text).len())
            .sum::<usize>();
        broken.extend(broken_links(path, &text));
    }
    assert!(checked >= 40, "only {checked} links found");
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn every_rone_command_of_the_readme_and_the_guide_parses() {
    let mut failures = Vec::new();
    let mut checked = 0;
    for path in documents() {
        let text = std::fs::read_to_string(&path).unwrap();
        for (line, words) in commands(&text) {
            checked += 1;
            if let Some(error) = parse_error(&words) {
                failures.push(format!(
                    "{}:{line}: {}\n{error}",
                    path.display(),
                    words.join(" ")
                ));
            }
        }
    }
    assert!(checked >= 30, "only {checked} commands found");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The checks see what they must: a broken link or anchor, a command that does not
/// parse, quotes, comments and continued lines.
#[test]
fn the_checks_find_broken_links_and_bad_commands() {
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("page.md");
    std::fs::write(
        dir.path().join("other.md"),
        "# Other\n## A `code` heading: yes\n",
    )
    .unwrap();
    let text = "# Page\n[ok](other.md#a-code-heading-yes) [gone](missing.md) \
                [bad](other.md#nope) [self](#page) `[not](a-link)` [web](https://x.invalid)\n\
                ```sh\nrone run --seed 3 \\\n  --set 'problem.variant=classic-markov'  # a comment\n\
                rone run --no-such-flag\nmpirun -np 2 rone run --bad-mpi-flag\ncargo test\n```\n\
                [in](code.md) ok\n";
    std::fs::write(&page, text).unwrap();
    let broken = broken_links(&page, text);
    assert_eq!(broken.len(), 3, "{broken:?}");
    assert!(broken[0].contains("missing.md") && broken[0].contains(":2:"));
    assert!(broken[1].contains("#nope"));
    assert!(broken[2].contains("code.md") && broken[2].contains(":10:"));
    let found = commands(text);
    assert_eq!(found.len(), 3);
    assert_eq!(
        found[0],
        (
            4,
            [
                "rone",
                "run",
                "--seed",
                "3",
                "--set",
                "problem.variant=classic-markov"
            ]
            .map(String::from)
            .to_vec()
        )
    );
    assert!(parse_error(&found[0].1).is_none());
    assert!(parse_error(&found[1].1).unwrap().contains("--no-such-flag"));
    assert_eq!(found[2].1[0], "rone", "under mpirun: {:?}", found[2].1);
    assert!(parse_error(&found[2].1).unwrap().contains("--bad-mpi-flag"));
    assert_eq!(
        shell_words(r#"a "b c" d\ e '#x' '&' &"#),
        ["a", "b c", "d e", "#x", "&"]
    );
    assert_eq!(shell_words("rone run > log 2>&1"), ["rone", "run"]);
}

/// The guide's chapter of every algorithm's keys (docs/keys.md), generated from their
/// declarations (`key_group!` in each algorithm's module).
fn key_tables() -> String {
    let mut text = String::from(
        "# The keys of every algorithm\n\n\
         Every key of the `[algorithm]` section, with what it allows, its meaning and its\n\
         default, for each value of `name`. This page is generated from the declarations\n\
         in each algorithm's module (`key_group!` in `crates/rone/src/optim/` and\n\
         `crates/rone/src/neat/`), and a test fails when it is out of date; regenerate it\n\
         with `RONE_WRITE_DOCS=1 cargo test -p rone-cli --bin rone docs`. A run's\n\
         `config.toml` records the values it used; [algorithms.md](algorithms.md) describes\n\
         each algorithm and its reference.\n",
    );
    let cell = |s: &str| s.replace('|', "\\|");
    for &name in Algorithm::NAMES {
        let summary = Algorithm::summary(name).expect("a listed name");
        text += &format!(
            "\n## `{name}`\n\n{summary}.\n\n| key | allowed | meaning and default |\n|---|---|---|\n"
        );
        for key in Algorithm::key_docs(name).expect("a listed name") {
            text += &format!(
                "| `{}` | {} | {} |\n",
                key.key,
                cell(&key.allowed),
                cell(&key.doc)
            );
        }
    }
    text
}

/// docs/keys.md is what the declarations say (with `RONE_WRITE_DOCS` set, it is written).
#[test]
fn the_table_of_keys_is_the_declarations() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/keys.md");
    let generated = key_tables();
    if std::env::var_os("RONE_WRITE_DOCS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let written = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        written == generated,
        "docs/keys.md is out of date: regenerate it with \
         `RONE_WRITE_DOCS=1 cargo test -p rone-cli --bin rone docs`"
    );
    for name in Algorithm::NAMES {
        assert!(generated.contains(&format!("\n## `{name}`\n")), "{name}");
    }
}

/// The guide's table of algorithms has a row for every algorithm of the list.
#[test]
fn the_guide_lists_every_algorithm() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/algorithms.md");
    let text = std::fs::read_to_string(path).unwrap();
    for name in Algorithm::NAMES {
        assert!(
            text.contains(&format!("\n| `{name}` | ")),
            "docs/algorithms.md has no row for `{name}`"
        );
    }
}
