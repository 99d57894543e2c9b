//! Assembles self-contained pages from the embedded assets.

/// Script and style assets, compiled into the crate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Asset {
    /// Decoding helpers and the staircase port.
    Common,
    /// The 3D player (canvas 2D).
    Player,
    /// The viewer page.
    Viewer,
    /// The study page.
    Study,
}

/// Shared decoding helpers.
pub const COMMON_JS: &str = include_str!("../assets/common.js");
/// The staircase port; also loadable by Node for tests.
pub const STAIRCASE_JS: &str = include_str!("../assets/staircase.js");
/// The player.
pub const PLAYER_JS: &str = include_str!("../assets/player.js");
/// The viewer page script.
pub const VIEWER_JS: &str = include_str!("../assets/viewer.js");
/// The study page script.
pub const STUDY_JS: &str = include_str!("../assets/study.js");
/// The pages' style sheet.
pub const STYLE_CSS: &str = include_str!("../assets/style.css");

/// Escapes text for HTML content and attributes.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

/// A page: title, body markup, the data JSON and the scripts, inline.
pub fn page(title: &str, body: &str, data_json: &str, assets: &[Asset]) -> String {
    let mut js = String::new();
    for a in assets {
        let src = match a {
            Asset::Common => {
                js.push_str(STAIRCASE_JS);
                js.push('\n');
                COMMON_JS
            }
            Asset::Player => PLAYER_JS,
            Asset::Viewer => VIEWER_JS,
            Asset::Study => STUDY_JS,
        };
        js.push_str(src);
        js.push('\n');
    }
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
<title>{}</title><style>{}</style></head><body>\n{}\n\
<script type=\"application/json\" id=\"mocap-data\">{}</script>\n<script>{}</script>\n</body></html>\n",
        escape(title),
        STYLE_CSS,
        body,
        data_json,
        js.replace("</script", "<\\/script")
    )
}
