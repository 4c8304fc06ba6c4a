//! [`Svg`]: a small writer of SVG text for the world picture: lines, polylines, polygons,
//! rectangles, circles and text (with an optional white halo), and a clip to the plot
//! rectangle. Coordinates are pixels; the caller does the world-to-picture transform.

use std::fmt::Write as _;

/// An SVG document being written.
pub struct Svg {
    body: String,
}

impl Svg {
    /// A document of `width` x `height` pixels on white.
    pub fn new(width: f64, height: f64) -> Self {
        let mut body = String::new();
        let _ = writeln!(
            body,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" \
             viewBox=\"0 0 {width:.0} {height:.0}\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\">"
        );
        let _ = writeln!(
            body,
            "<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>"
        );
        Self { body }
    }

    /// The finished document.
    pub fn finish(mut self) -> String {
        self.body.push_str("</svg>\n");
        self.body
    }

    /// A straight line, optionally dashed (`dash` as SVG's `stroke-dasharray`).
    #[allow(clippy::too_many_arguments)]
    pub fn line(
        &mut self,
        x1: f64,
        y1: f64,
        x2: f64,
        y2: f64,
        stroke: &str,
        width: f64,
        dash: Option<&str>,
    ) {
        let dash = dash_attr(dash);
        let _ = writeln!(
            self.body,
            "<line x1=\"{x1:.1}\" y1=\"{y1:.1}\" x2=\"{x2:.1}\" y2=\"{y2:.1}\" stroke=\"{stroke}\" stroke-width=\"{width}\"{dash}/>"
        );
    }

    /// An open polyline with round joins and caps.
    pub fn polyline(&mut self, points: &[(f64, f64)], stroke: &str, width: f64) {
        let _ = writeln!(
            self.body,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{stroke}\" stroke-width=\"{width}\" \
             stroke-linejoin=\"round\" stroke-linecap=\"round\"/>",
            points_attr(points)
        );
    }

    /// A filled, outlined polygon.
    pub fn polygon(&mut self, points: &[(f64, f64)], fill: &str, stroke: &str, width: f64) {
        let _ = writeln!(
            self.body,
            "<polygon points=\"{}\" fill=\"{fill}\" stroke=\"{stroke}\" stroke-width=\"{width}\"/>",
            points_attr(points)
        );
    }

    /// A filled, outlined axis-aligned rectangle.
    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, fill: &str, stroke: &str) {
        let _ = writeln!(
            self.body,
            "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" fill=\"{fill}\" stroke=\"{stroke}\"/>"
        );
    }

    /// A circle, optionally dashed.
    #[allow(clippy::too_many_arguments)]
    pub fn circle(
        &mut self,
        cx: f64,
        cy: f64,
        r: f64,
        fill: &str,
        stroke: &str,
        width: f64,
        dash: Option<&str>,
    ) {
        let dash = dash_attr(dash);
        let _ = writeln!(
            self.body,
            "<circle cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"{r:.1}\" fill=\"{fill}\" stroke=\"{stroke}\" stroke-width=\"{width}\"{dash}/>"
        );
    }

    /// A text anchored (`start`, `middle`, `end`) at (x, y), the baseline at y.
    pub fn text(&mut self, x: f64, y: f64, style: TextStyle, anchor: &str, text: &str) {
        let weight = if style.bold {
            " font-weight=\"bold\""
        } else {
            ""
        };
        let halo = if style.halo {
            " stroke=\"#ffffff\" stroke-width=\"2\" stroke-opacity=\"0.85\" stroke-linejoin=\"round\" paint-order=\"stroke\""
        } else {
            ""
        };
        let _ = writeln!(
            self.body,
            "<text x=\"{x:.1}\" y=\"{y:.1}\" font-size=\"{}\" fill=\"{}\" text-anchor=\"{anchor}\"{weight}{halo}>{}</text>",
            style.size,
            style.fill,
            escape(text)
        );
    }

    /// Starts a group clipped to the plot rectangle.
    pub fn begin_clip(&mut self, x: f64, y: f64, w: f64, h: f64) {
        let _ = writeln!(
            self.body,
            "<defs><clipPath id=\"plot\"><rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\"/></clipPath></defs>\n<g clip-path=\"url(#plot)\">"
        );
    }

    pub fn end_clip(&mut self) {
        self.body.push_str("</g>\n");
    }
}

/// How a text is drawn.
#[derive(Debug, Clone, Copy)]
pub struct TextStyle {
    /// Font size [px].
    pub size: f64,
    /// Colour.
    pub fill: &'static str,
    /// Bold or regular.
    pub bold: bool,
    /// A white outline, to stay readable over the drawing.
    pub halo: bool,
}

impl TextStyle {
    /// The style at another size.
    pub const fn sized(self, size: f64) -> Self {
        Self { size, ..self }
    }

    /// The style in bold.
    pub const fn bold(self) -> Self {
        Self { bold: true, ..self }
    }
}

fn points_attr(points: &[(f64, f64)]) -> String {
    points
        .iter()
        .map(|(x, y)| format!("{x:.1},{y:.1}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The `stroke-dasharray` attribute for `dash` (none for a solid stroke).
fn dash_attr(dash: Option<&str>) -> String {
    dash.map_or(String::new(), |d| format!(" stroke-dasharray=\"{d}\""))
}

/// Text for an SVG element: `&`, `<` and `>` escaped.
pub fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_a_clip_group_closes() {
        assert_eq!(escape("a<b & c>"), "a&lt;b &amp; c&gt;");
        let mut svg = Svg::new(10.0, 10.0);
        svg.begin_clip(0.0, 0.0, 5.0, 5.0);
        svg.end_clip();
        let text = svg.finish();
        assert!(
            text.contains("<g clip-path=\"url(#plot)\">\n</g>\n</svg>\n"),
            "{text}"
        );
    }
}
