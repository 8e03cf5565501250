//! `rone replay`: one episode as a self-contained HTML page (no network access needed)
//! that animates it: for the swarm, the arena, the nest, the emptied cells and the
//! robots with their heading, LEDs, energy and load; for the double pole, the cart and
//! both poles; with play, pause, speed and a time slider, and the score over time.
//!
//! The page's data is the JSON of a problem's replay ([`rone::problems::Problem::replay`]),
//! embedded in the page. While it plays, the page's `<body>`
//! carries the shown frame in `data-frame` and its title says "rone replay, frame N"
//! (or "error: …" if its script fails), for tests in a headless browser.

use rone::controller::{ControllerError, ControllerFile};
use rone::files::{FileKind, WriteError, same_file, write_atomically};
use std::path::{Path, PathBuf};

/// The page, with `__REPLAY__` where the data goes.
const TEMPLATE: &str = include_str!("replay.html");

/// A replay page rone wrote: it starts as the template does.
const PAGE_KIND: FileKind = FileKind::starting_with(
    "a replay page",
    "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>rone replay</title>",
);

/// The page of `replay` (a problem's replay JSON) headed `title`.
pub fn html(replay: &serde_json::Value, title: &str) -> String {
    let mut data = replay.clone();
    data["title"] = title.into();
    // Inside a <script> element, "<" must not start a tag.
    let json = serde_json::to_string(&data)
        .expect("a replay serialises")
        .replace('<', "\\u003c");
    TEMPLATE.replace("__REPLAY__", &json)
}

/// Why an episode could not be replayed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// The controller file could not be used.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// The controller's problem has no replay (car racing, which `rone torcs trace`
    /// draws; an environment outside rone).
    #[error("{}: {reason}", path.display())]
    Unavailable {
        /// The controller file.
        path: PathBuf,
        /// Why, and where its episodes can be seen instead.
        reason: &'static str,
    },
    /// The page would be written over the controller it replays.
    #[error("{}: is the controller file being replayed; give --out another name", out.display())]
    OwnInput {
        /// The page's path.
        out: PathBuf,
    },
    /// The page could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Writes to `out` the page of one episode of the controller at `path` (of a problem
/// with a replay: the swarm, the double pole): the first of the conditions `rone eval
/// --seed seed` uses. Returns the number of frames. `out` may replace only a replay page
/// rone wrote (never the controller, a link, or another file).
pub fn write_page(path: &Path, seed: u64, out: &Path) -> Result<usize, ReplayError> {
    if same_file(path, out) {
        return Err(ReplayError::OwnInput {
            out: out.to_path_buf(),
        });
    }
    rone::files::check_writable(out, &PAGE_KIND)?;
    let (file, config) = ControllerFile::read(path)?;
    let encoding = file.body.encoding();
    let genotype = file.body.genotype();
    let problem = config.build();
    let condition = problem.variation_space().eval_conditions(seed, 1).remove(0);
    let make = || encoding.controller(&genotype);
    let replay = problem
        .replay(&make, &condition)
        .map_err(|no| ReplayError::Unavailable {
            path: path.to_path_buf(),
            reason: no.reason,
        })?;
    let title = format!(
        "{} — {} (seed {seed}): score {}",
        path.display(),
        replay["kind"].as_str().unwrap_or_default(),
        replay["score"]
    );
    write_atomically(out, html(&replay, &title).as_bytes(), &PAGE_KIND)?;
    Ok(replay["frames"].as_array().map_or(0, Vec::len))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_data_goes_into_the_page_and_cannot_close_its_script() {
        let page = html(
            &serde_json::json!({"kind": "double-pole", "frames": [[0.0, 0.1, 0.0]]}),
            "a </script> title",
        );
        assert!(page.contains(r#""kind":"double-pole""#));
        assert!(page.contains(r#"a \u003c/script> title"#));
        assert!(!page.contains("__REPLAY__"));
        assert_eq!(page.matches("</script>").count(), 3);
    }
}
