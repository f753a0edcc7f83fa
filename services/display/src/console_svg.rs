//! A console frame as SVG: the terminal cells the console drew (a ratatui buffer), each run of
//! equally styled cells as one text element at fixed cell positions, in a monospaced font. This
//! is what `hexapod render --console` writes, for the README's picture and the reference image
//! that pins the console's colours.

use std::fmt::Write as _;

use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use ratatui::style::{Color, Modifier};

use crate::Console;
use crate::svg::escape;

/// Cell width and height in pixels, and the font size that fills them.
const CELL_W: f64 = 9.0;
/// See [`CELL_W`].
const CELL_H: f64 = 18.0;
/// See [`CELL_W`].
const FONT_PX: f64 = 15.0;
/// The terminal's own background and foreground.
const BACKGROUND: &str = "#101418";
/// See [`BACKGROUND`].
const FOREGROUND: &str = "#d8dde3";

/// A terminal colour as the usual xterm palette shows it.
fn rgb(c: Color, default: &'static str) -> String {
    let named = match c {
        Color::Reset => default,
        Color::Black => "#000000",
        Color::Red => "#cd3131",
        Color::Green => "#0dbc79",
        Color::Yellow => "#e5e510",
        Color::Blue => "#2472c8",
        Color::Magenta => "#bc3fbc",
        Color::Cyan => "#11a8cd",
        Color::Gray => "#b0b0b0",
        Color::DarkGray => "#666666",
        Color::LightRed => "#f14c4c",
        Color::LightGreen => "#23d18b",
        Color::LightYellow => "#f5f543",
        Color::LightBlue => "#3b8eea",
        Color::LightMagenta => "#d670d6",
        Color::LightCyan => "#29b8db",
        Color::White => "#ffffff",
        Color::Rgb(r, g, b) => return format!("#{r:02x}{g:02x}{b:02x}"),
        Color::Indexed(i) => return format!("#{i:02x}{i:02x}{i:02x}"),
    };
    named.to_owned()
}

/// The buffer as SVG.
pub fn buffer_svg(buf: &Buffer) -> String {
    let (w, h) = (buf.area.width, buf.area.height);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{0}" height="{1}" viewBox="0 0 {0} {1}" font-family="DejaVu Sans Mono, monospace" font-size="{FONT_PX}"><rect width="100%" height="100%" fill="{BACKGROUND}"/>"#,
        f64::from(w) * CELL_W,
        f64::from(h) * CELL_H
    );
    for y in 0..h {
        let mut x = 0;
        while x < w {
            let first = &buf[(x, y)];
            let (fg, bg, bold) = (first.fg, first.bg, first.modifier.contains(Modifier::BOLD));
            let mut run = Vec::new();
            let start = x;
            while x < w {
                let c = &buf[(x, y)];
                if (c.fg, c.bg, c.modifier.contains(Modifier::BOLD)) != (fg, bg, bold) {
                    break;
                }
                run.push(c.symbol().to_owned());
                x += 1;
            }
            if bg != Color::Reset {
                let _ = write!(
                    s,
                    r#"<rect x="{:.0}" y="{:.0}" width="{:.0}" height="{CELL_H}" fill="{}"/>"#,
                    f64::from(start) * CELL_W,
                    f64::from(y) * CELL_H,
                    run.len() as f64 * CELL_W,
                    rgb(bg, BACKGROUND)
                );
            }
            // The run without its blank ends; each cell at its own column, so that a glyph of
            // another width never shifts the next ones.
            let blank = |t: &String| t.trim().is_empty();
            let (Some(first), Some(last)) = (
                run.iter().position(|t| !blank(t)),
                run.iter().rposition(|t| !blank(t)),
            ) else {
                continue;
            };
            let xs: Vec<String> = (first..=last)
                .map(|k| format!("{:.0}", (f64::from(start) + k as f64) * CELL_W))
                .collect();
            let text: String = run[first..=last]
                .iter()
                .map(|t| if blank(t) { " " } else { t.as_str() })
                .collect();
            let _ = write!(
                s,
                r#"<text xml:space="preserve" x="{}" y="{:.1}" fill="{}"{}>{}</text>"#,
                xs.join(" "),
                f64::from(y) * CELL_H + CELL_H * 0.78,
                rgb(fg, FOREGROUND),
                if bold { r#" font-weight="bold""# } else { "" },
                escape(&text)
            );
        }
    }
    s.push_str("</svg>");
    s
}

/// One frame of a console drawn at a terminal size (the console's clock advances a frame).
pub fn frame(console: &mut Console, width: u16, height: u16) -> Buffer {
    let mut t = match Terminal::new(TestBackend::new(width, height)) {
        Ok(t) => t,
        Err(e) => match e {},
    };
    // A test backend's draw cannot fail.
    let _ = t.draw(|f| console.draw(f));
    t.backend().buffer().clone()
}

/// One frame of a console at a terminal size, as SVG.
pub fn frame_svg(console: &mut Console, width: u16, height: u16) -> String {
    buffer_svg(&frame(console, width, height))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::console::tests::{plan, vehicle};

    #[test]
    fn every_drawn_cell_is_in_the_svg_with_its_colour() {
        let mut c = Console::new(vehicle());
        c.plan(plan(hexapod_ipc_types::Warnings::BODY_LIMIT));
        let svg = frame_svg(&mut c, 120, 40);
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        assert!(svg.contains("MODE D Dual Tripod"), "{svg}");
        // BODY LIMIT in the alarm's red, the support marks in their white.
        assert!(svg.contains(r##"fill="#cd3131" font-weight="bold">BODY LIMIT"##));
        assert!(svg.contains(r##"fill="#ffffff" font-weight="bold">X<"##));
        assert!(svg.contains('⠀') || svg.chars().any(|c| ('\u{2801}'..='\u{28ff}').contains(&c)));
    }
}
