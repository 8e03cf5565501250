//! `rone replay`: one episode as a self-contained HTML page (no network access needed)
//! that animates it: for the swarm, the arena, the nest, the emptied cells and the
//! robots with their heading, LEDs, energy and load; for the double pole, the cart and
//! both poles; with play, pause, speed and a time slider, and the score over time.
//!
//! The page's data is the JSON of a problem's replay (`SwarmForaging::replay`,
//! `DoublePole::replay`), embedded in the page. While it plays, the page's `<body>`
//! carries the shown frame in `data-frame` and its title says "rone replay, frame N"
//! (or "error: …" if its script fails), for tests in a headless browser.

/// The page, with `__REPLAY__` where the data goes.
const TEMPLATE: &str = include_str!("replay.html");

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
