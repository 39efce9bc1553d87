//! SVG top view of a cell: the floor grid, the worst risk per cell over
//! the cycle as a heat map, components, human areas, mandatory access areas, the
//! stopping robot's sweep and the TCP path, with a legend and a scale bar.
//!
//! The SVG is written by hand (no dependency): a `Canvas` holds the world→pixel
//! transform of one panel and each layer is a small function drawing onto it, so a
//! second panel (before/after) or a measures layer only adds a canvas or a function.
//! Labels go through `Labels`, which places each one at the first candidate spot
//! that does not overlap an earlier one.

use crate::cell::{Cell, ComponentShape, Grid};
use crate::geometry::{FloorPoint, FloorRect, bounding_rect};
use crate::grids::BitGrid;
use crate::measures::Measure;
use crate::report::robot_sweep;
use crate::risk::{Assessment, RiskModel};
use crate::scene::Scene;

/// The grid's longer side is drawn about this long, px.
const PLOT_TARGET_PX: f64 = 720.0;
const MARGIN_LEFT_PX: f64 = 64.0;
const MARGIN_TOP_PX: f64 = 92.0;
const MARGIN_BOTTOM_PX: f64 = 56.0;
const LEGEND_GAP_PX: f64 = 36.0;
const LEGEND_WIDTH_PX: f64 = 300.0;
/// Grid lines closer than this are thinned to every N cells, which also keeps the
/// file small for fine grids.
const MIN_GRID_LINE_PX: f64 = 6.0;
/// Axis ticks at least this far apart, px.
const MIN_TICK_PX: f64 = 60.0;
/// The scale bar is the longest round length up to this, px.
const MAX_SCALE_BAR_PX: f64 = 180.0;
/// Frame dots on the TCP path stay below this many, so long trajectories stay legible.
const MAX_TCP_DOTS: usize = 200;
/// Direction arrows along the TCP path, at most.
const TCP_ARROWS: usize = 4;
/// A frame-to-frame step shorter than this has no room for an arrow between its dots, px.
const MIN_ARROW_STEP_PX: f64 = 16.0;

const FONT_FAMILY: &str = "DejaVu Sans, Helvetica, Arial, sans-serif";
/// Average advance of a character of the font, in ems: labels are placed and fitted
/// on this estimate, since an SVG writer cannot measure text.
const CHAR_EM: f64 = 0.6;

/// Heat-map colours of risk levels 1..5: green, yellow, orange, red, dark red.
const LEVEL_COLOURS: [&str; 5] = ["#43a047", "#fdd835", "#fb8c00", "#e53935", "#7f0000"];
const HEAT_OPACITY: f64 = 0.85;
/// Colours per person type, in the order of `humans.types`: kept clear of the
/// green–red heat scale so an area outline never reads as a risk level.
const PERSON_COLOURS: [&str; 6] = ["#1565c0", "#8e24aa", "#00838f", "#6d4c41", "#c2185b", "#546e7a"];
const COMPONENT_FILL: &str = "#bdbdbd";
const COMPONENT_STROKE: &str = "#616161";
const MHAA_COLOUR: &str = "#212121";
const SWEEP_COLOUR: &str = "#283593";
const TCP_COLOUR: &str = "#000000";
const ACCEPTED_COLOUR: &str = "#2e7d32";
const FENCE_COLOUR: &str = "#37474f";
const CURTAIN_COLOUR: &str = "#d81b60";
const ZONE_COLOUR: &str = "#00897b";
const MEASURE_LABEL_COLOUR: &str = "#263238";
const REJECTED_COLOUR: &str = "#c62828";

/// The top view as a standalone SVG document.
pub fn top_view(cell: &Cell, scene: &Scene, model: &RiskModel, assessment: &Assessment) -> String {
    top_view_with_measures(cell, scene, model, assessment, &[])
}

/// The top view with prevention measures drawn on it: fences as thick dark lines,
/// light curtains as dashed lines, TCP speed zones as rectangles.
pub fn top_view_with_measures(
    cell: &Cell,
    scene: &Scene,
    model: &RiskModel,
    assessment: &Assessment,
    measures: &[Measure],
) -> String {
    let view = View { cell, scene, model, assessment, measures, heading: "top view" };
    let (body, width, height) = panel_body(&view);
    document(width, height, &view, &body)
}

/// The cell without measures, then one panel per set of measures (`propose
/// --alternatives`), side by side at the same scale: (heading, assessment, measures).
pub fn before_and_after_each(
    cell: &Cell,
    scene: &Scene,
    model: &RiskModel,
    before: &Assessment,
    sets: &[(String, &Assessment, &[Measure])],
) -> String {
    let without = View { cell, scene, model, assessment: before, measures: &[], heading: "without measures" };
    let (left, mut width, mut height) = panel_body(&without);
    // Element ids stay unique in the one document.
    let mut body = format!("<g id=\"before\">\n{}</g>\n", left.replace(" id=\"", " id=\"before-"));
    let mut last = without;
    for (k, (heading, assessment, measures)) in sets.iter().enumerate() {
        let view = View { cell, scene, model, assessment, measures, heading };
        let (panel, w, h) = panel_body(&view);
        // The first set keeps the plain ids (`after`), the others are numbered.
        let (id, panel) = if k == 0 {
            ("after".to_string(), panel)
        } else {
            let id = format!("after-{}", k + 1);
            let panel = panel.replace(" id=\"", &format!(" id=\"{id}-"));
            (id, panel)
        };
        body.push_str(&format!("<g id=\"{id}\" transform=\"translate({} 0)\">\n{panel}</g>\n", num(width)));
        width += w;
        height = height.max(h);
        last = view;
    }
    document(width, height, &last, &body)
}

/// One panel: title, top view and legend; with its width and height, px.
fn panel_body(view: &View) -> (String, f64, f64) {
    let scene = view.scene;
    let canvas = Canvas::for_grid(&scene.grid, MARGIN_LEFT_PX, MARGIN_TOP_PX);
    let worst = worst_per_cell(scene.grid.len(), &view.assessment.r_grid);
    let mut body = String::new();
    title(&mut body, view);
    panel(&mut body, &canvas, view, &worst);
    let legend_x = canvas.left + canvas.width() + LEGEND_GAP_PX;
    let legend_bottom = legend(&mut body, legend_x, canvas.top, &canvas, view, &worst);
    let width = legend_x + LEGEND_WIDTH_PX;
    let height = (canvas.top + canvas.height() + MARGIN_BOTTOM_PX).max(legend_bottom + 16.0);
    (body, width, height)
}

/// Acceptance rate against search budget (`eval`): for each budget up to `budget_s`,
/// the share of the cells whose first accepted proposal came within it. One search
/// per cell with the largest budget gives the whole curve, since a search with a
/// smaller budget runs the same iterations up to that point.
pub fn acceptance_vs_budget(title: &str, first_accepted_s: &[Option<f64>], budget_s: f64) -> String {
    const W: f64 = 640.0;
    const H: f64 = 400.0;
    const LEFT: f64 = 64.0;
    const RIGHT: f64 = 24.0;
    const TOP: f64 = 56.0;
    const BOTTOM: f64 = 56.0;
    let (pw, ph) = (W - LEFT - RIGHT, H - TOP - BOTTOM);
    let budget = if budget_s > 0.0 { budget_s } else { 1.0 };
    let n = first_accepted_s.len().max(1) as f64;
    let x = |t: f64| LEFT + t.clamp(0.0, budget) / budget * pw;
    let y = |rate: f64| TOP + (1.0 - rate) * ph;
    let mut times: Vec<f64> = first_accepted_s.iter().flatten().copied().filter(|t| *t <= budget).collect();
    times.sort_by(f64::total_cmp);
    let mut d = format!("M{} {}", num(x(0.0)), num(y(0.0)));
    for (k, t) in times.iter().enumerate() {
        d.push_str(&format!(" H{} V{}", num(x(*t)), num(y((k + 1) as f64 / n))));
    }
    d.push_str(&format!(" H{}", num(x(budget))));
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" viewBox=\"0 0 {W} {H}\" font-family=\"{FONT_FAMILY}\">\n<title>{} — acceptance against budget</title>\n<rect width=\"{W}\" height=\"{H}\" fill=\"#fafafa\"/>\n",
        esc(title)
    );
    s.push_str(&format!(
        "<text x=\"{LEFT}\" y=\"28\" font-size=\"16\" font-weight=\"bold\" fill=\"#212121\">{} — accepted proposals against search budget</text>\n",
        esc(title)
    ));
    s.push_str(&format!(
        "<text x=\"{LEFT}\" y=\"46\" font-size=\"11\" fill=\"#616161\">{} of {} cells accepted within {} s</text>\n",
        times.len(),
        first_accepted_s.len(),
        crate::text::number(budget)
    ));
    let x_step = tick_step(pw / budget, MIN_TICK_PX);
    for t in ticks(0.0, budget, x_step) {
        s.push_str(&format!(
            "<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\" stroke=\"#e0e0e0\"/><text x=\"{0}\" y=\"{3}\" font-size=\"11\" text-anchor=\"middle\">{4}</text>\n",
            num(x(t)),
            num(TOP),
            num(TOP + ph),
            num(TOP + ph + 16.0),
            metres(t, x_step)
        ));
    }
    for k in 0..=4 {
        let rate = k as f64 / 4.0;
        s.push_str(&format!(
            "<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\" stroke=\"#e0e0e0\"/><text x=\"{3}\" y=\"{4}\" font-size=\"11\" text-anchor=\"end\">{5} %</text>\n",
            num(LEFT),
            num(y(rate)),
            num(LEFT + pw),
            num(LEFT - 6.0),
            num(y(rate) + 4.0),
            k * 25
        ));
    }
    s.push_str(&format!(
        "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#616161\"/>\n<path id=\"acceptance\" d=\"{d}\" fill=\"none\" stroke=\"{ACCEPTED_COLOUR}\" stroke-width=\"2\"/>\n",
        num(pw),
        num(ph)
    ));
    s.push_str(&format!(
        "<text x=\"{}\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\">search budget (s)</text>\n<text x=\"16\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\" transform=\"rotate(-90 16 {})\">cells accepted</text>\n</svg>\n",
        num(LEFT + pw / 2.0),
        num(H - 14.0),
        num(TOP + ph / 2.0),
        num(TOP + ph / 2.0)
    ));
    s
}

/// What one panel shows.
struct View<'a> {
    cell: &'a Cell,
    scene: &'a Scene,
    model: &'a RiskModel,
    assessment: &'a Assessment,
    measures: &'a [Measure],
    /// What the panel shows, after the cell's name in its title.
    heading: &'a str,
}

impl View<'_> {
    fn accepted(&self) -> bool {
        self.assessment.max_risk <= self.model.acceptable && self.assessment.mhaa_blocked.is_empty()
    }
    fn person_colour(&self, human: &str) -> &'static str {
        let k = self.cell.file.humans.types.keys().position(|t| t == human).unwrap_or(0);
        PERSON_COLOURS[k % PERSON_COLOURS.len()]
    }
}

/// World→pixel transform of one panel: a fixed scale, world y up turned into SVG y down.
#[derive(Debug, Clone, Copy)]
struct Canvas {
    left: f64,
    top: f64,
    px_per_m: f64,
    cell_px: f64,
    world: FloorRect,
    nx: usize,
    ny: usize,
}

impl Canvas {
    /// Whole pixels per cell where the grid allows it, so that heat-map cells meet
    /// without antialiasing seams.
    fn for_grid(grid: &Grid, left: f64, top: f64) -> Canvas {
        let n = grid.nx.max(grid.ny).max(1) as f64;
        let cell_px = if n <= PLOT_TARGET_PX { (PLOT_TARGET_PX / n).floor() } else { PLOT_TARGET_PX / n };
        Canvas { left, top, px_per_m: cell_px / grid.cell_m, cell_px, world: grid.rect(), nx: grid.nx, ny: grid.ny }
    }
    fn x(&self, wx: f64) -> f64 {
        self.left + (wx - self.world.min[0]) * self.px_per_m
    }
    fn y(&self, wy: f64) -> f64 {
        self.top + (self.world.max[1] - wy) * self.px_per_m
    }
    fn len(&self, m: f64) -> f64 {
        m * self.px_per_m
    }
    fn width(&self) -> f64 {
        self.nx as f64 * self.cell_px
    }
    fn height(&self) -> f64 {
        self.ny as f64 * self.cell_px
    }
    /// Left pixel edge of column `ix`.
    fn col(&self, ix: usize) -> f64 {
        self.left + ix as f64 * self.cell_px
    }
    /// Top pixel edge of row `iy` (rows count up from the world's lower edge).
    fn row_top(&self, iy: usize) -> f64 {
        self.top + (self.ny - 1 - iy) as f64 * self.cell_px
    }
    fn plot_box(&self) -> PxRect {
        PxRect { x0: self.left, y0: self.top, x1: self.left + self.width(), y1: self.top + self.height() }
    }
    /// A floor rectangle in pixels.
    fn rect(&self, r: &FloorRect) -> PxRect {
        PxRect { x0: self.x(r.min[0]), y0: self.y(r.max[1]), x1: self.x(r.max[0]), y1: self.y(r.min[1]) }
    }
    /// `points` attribute of a floor polygon or polyline.
    fn points(&self, pts: &[FloorPoint]) -> String {
        pts.iter().map(|p| format!("{},{}", num(self.x(p[0])), num(self.y(p[1])))).collect::<Vec<_>>().join(" ")
    }
}

/// An axis-aligned box in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PxRect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl PxRect {
    fn around(cx: f64, cy: f64, w: f64, h: f64) -> PxRect {
        PxRect { x0: cx - w / 2.0, y0: cy - h / 2.0, x1: cx + w / 2.0, y1: cy + h / 2.0 }
    }
    fn overlaps(&self, o: &PxRect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    fn inside(&self, o: &PxRect) -> bool {
        self.x0 >= o.x0 && self.y0 >= o.y0 && self.x1 <= o.x1 && self.y1 <= o.y1
    }
    fn cx(&self) -> f64 {
        (self.x0 + self.x1) / 2.0
    }
    fn cy(&self) -> f64 {
        (self.y0 + self.y1) / 2.0
    }
    fn w(&self) -> f64 {
        self.x1 - self.x0
    }
    fn h(&self) -> f64 {
        self.y1 - self.y0
    }
}

/// One line of a label.
struct Line {
    text: String,
    size: f64,
    bold: bool,
    colour: &'static str,
}

impl Line {
    fn new(text: impl Into<String>, size: f64, bold: bool, colour: &'static str) -> Line {
        Line { text: text.into(), size, bold, colour }
    }
    fn width(&self) -> f64 {
        text_width(&self.text, self.size)
    }
}

/// The text layer of a panel: labels placed so that they do not overlap each other
/// or reserved marks, and if possible not what they would hide (the robot's sweep,
/// where the heat map is); drawn last with a white halo so they read over any layer.
struct Labels {
    bounds: PxRect,
    taken: Vec<PxRect>,
    avoid: Vec<PxRect>,
    svg: String,
}

impl Labels {
    fn new(bounds: PxRect) -> Labels {
        Labels { bounds, taken: Vec::new(), avoid: Vec::new(), svg: String::new() }
    }
    /// Keeps labels off a mark (the robot base, say).
    fn reserve(&mut self, r: PxRect) {
        self.taken.push(r);
    }
    /// Keeps labels off a region where another spot is free.
    fn avoid(&mut self, r: PxRect) {
        self.avoid.push(r);
    }
    /// Places the lines, centred on the first candidate centre where they fit inside
    /// the panel without overlap (first clear of the avoided regions too), else on the
    /// first candidate. `upright` turns the label to read bottom-to-top (for tall,
    /// narrow shapes).
    fn add(&mut self, lines: &[Line], candidates: &[(f64, f64)], upright: bool) {
        let w = lines.iter().map(Line::width).fold(0.0, f64::max);
        let h: f64 = lines.iter().map(|l| l.size * 1.2).sum();
        let (bw, bh) = if upright { (h, w) } else { (w, h) };
        let fits = |c: &&(f64, f64), strict: bool| {
            let b = PxRect::around(c.0, c.1, bw, bh);
            b.inside(&self.bounds)
                && !self.taken.iter().any(|t| t.overlaps(&b))
                && !(strict && self.avoid.iter().any(|t| t.overlaps(&b)))
        };
        let chosen = candidates.iter().find(|c| fits(c, true)).or_else(|| candidates.iter().find(|c| fits(c, false)));
        let Some(&(cx, cy)) = chosen.or(candidates.first()) else {
            return;
        };
        self.taken.push(PxRect::around(cx, cy, bw, bh));
        let rotate =
            if upright { format!(" transform=\"rotate(-90 {} {})\"", num(cx), num(cy)) } else { String::new() };
        self.svg.push_str(&format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" class=\"halo\"{rotate}>",
            num(cx),
            num(cy - h / 2.0)
        ));
        for l in lines {
            self.svg.push_str(&format!(
                "<tspan x=\"{}\" dy=\"{}\" font-size=\"{}\"{} fill=\"{}\">{}</tspan>",
                num(cx),
                num(l.size * 1.2),
                num(l.size),
                if l.bold { " font-weight=\"bold\"" } else { "" },
                l.colour,
                esc(&l.text)
            ));
        }
        self.svg.push_str("</text>\n");
    }
}

/// Estimated width of a text, px.
fn text_width(s: &str, size: f64) -> f64 {
    s.chars().count() as f64 * size * CHAR_EM
}

/// Escapes text and attribute values.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}

/// A pixel coordinate with at most two decimals and no trailing zeros: the bulk of
/// the file is numbers.
fn num(v: f64) -> String {
    let s = format!("{:.2}", v + 0.0);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// The worst level per cell over all frames, `[iy * nx + ix]`.
fn worst_per_cell(cells: usize, r_grid: &[u8]) -> Vec<u8> {
    let mut worst = vec![0u8; cells];
    if cells == 0 {
        return worst;
    }
    for frame in r_grid.chunks_exact(cells) {
        for (w, &r) in worst.iter_mut().zip(frame) {
            *w = (*w).max(r);
        }
    }
    worst
}

/// A horizontal run of cells of one non-zero value.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Run {
    iy: usize,
    ix: usize,
    len: usize,
    value: u8,
}

/// Row-wise runs of equal non-zero values: one SVG shape per run instead of per cell.
fn runs(nx: usize, ny: usize, at: impl Fn(usize, usize) -> u8) -> Vec<Run> {
    let mut out = Vec::new();
    for iy in 0..ny {
        let mut ix = 0;
        while ix < nx {
            let value = at(ix, iy);
            let start = ix;
            while ix < nx && at(ix, iy) == value {
                ix += 1;
            }
            if value > 0 {
                out.push(Run { iy, ix: start, len: ix - start, value });
            }
        }
    }
    out
}

/// One top-view panel: the layers bottom to top, then the labels. Labels are placed
/// in layer order, so areas (what the engineer reads first) get their spots first.
fn panel(out: &mut String, c: &Canvas, v: &View, worst: &[u8]) {
    let sweep = robot_sweep(v.scene);
    let mut labels = Labels::new(c.plot_box());
    reserve_marks(c, v, &sweep, &mut labels);
    out.push_str(&format!(
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>\n",
        num(c.left),
        num(c.top),
        num(c.width()),
        num(c.height())
    ));
    grid_lines(out, c);
    areas(out, c, v, &mut labels);
    components(out, c, v, &mut labels);
    sweep_fill(out, c, &sweep);
    heat_map(out, c, worst);
    sweep_outline(out, c, &sweep);
    mandatory_access(out, c, v, &mut labels);
    measures(out, c, v, &mut labels);
    tcp_path(out, c, v, &mut labels);
    axes(out, c);
    out.push_str("<g id=\"labels\">\n");
    out.push_str(&labels.svg);
    out.push_str("</g>\n");
}

/// Claims the spots of the fixed marks before any label is placed, and asks labels
/// to keep off the sweep, where the heat map and the TCP path are.
fn reserve_marks(c: &Canvas, v: &View, sweep: &BitGrid, labels: &mut Labels) {
    let base = &v.scene.base.translation;
    labels.reserve(PxRect::around(c.x(base.x), c.y(base.y), 16.0, 16.0));
    if let Some(p) = v.scene.tcp_pos.first() {
        labels.reserve(PxRect::around(c.x(p.x), c.y(p.y), 10.0, 10.0));
    }
    for r in runs(c.nx, c.ny, |ix, iy| u8::from(sweep.get(ix, iy))) {
        let x0 = c.col(r.ix);
        let y0 = c.row_top(r.iy);
        labels.avoid(PxRect { x0, y0, x1: x0 + r.len as f64 * c.cell_px, y1: y0 + c.cell_px });
    }
}

/// Light lines every cell (or every N cells), stronger ones at the axis ticks, and
/// the grid's frame.
fn grid_lines(out: &mut String, c: &Canvas) {
    let every = (MIN_GRID_LINE_PX / c.cell_px).ceil().max(1.0) as usize;
    let mut d = String::new();
    for ix in (0..=c.nx).step_by(every) {
        d.push_str(&format!("M{} {}V{}", num(c.col(ix)), num(c.top), num(c.top + c.height())));
    }
    for iy in (0..=c.ny).step_by(every) {
        let y = c.top + c.height() - iy as f64 * c.cell_px;
        d.push_str(&format!("M{} {}H{}", num(c.left), num(y), num(c.left + c.width())));
    }
    out.push_str(&format!("<path id=\"grid\" d=\"{d}\" stroke=\"#e8e8e8\" stroke-width=\"0.6\" fill=\"none\"/>\n"));
    let step = tick_step(c.px_per_m, MIN_TICK_PX);
    let mut major = String::new();
    for x in ticks(c.world.min[0], c.world.max[0], step) {
        major.push_str(&format!("M{} {}V{}", num(c.x(x)), num(c.top), num(c.top + c.height())));
    }
    for y in ticks(c.world.min[1], c.world.max[1], step) {
        major.push_str(&format!("M{} {}H{}", num(c.left), num(c.y(y)), num(c.left + c.width())));
    }
    out.push_str(&format!("<path d=\"{major}\" stroke=\"#cfcfcf\" stroke-width=\"0.9\" fill=\"none\"/>\n"));
}

/// Tick marks and labels in metres on the lower and left edges, the frame and the
/// axis names.
fn axes(out: &mut String, c: &Canvas) {
    let step = tick_step(c.px_per_m, MIN_TICK_PX);
    let (bottom, left) = (c.top + c.height(), c.left);
    let mut marks = String::new();
    let mut text = String::new();
    for x in ticks(c.world.min[0], c.world.max[0], step) {
        marks.push_str(&format!("M{} {}v5", num(c.x(x)), num(bottom)));
        text.push_str(&format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            num(c.x(x)),
            num(bottom + 17.0),
            metres(x, step)
        ));
    }
    for y in ticks(c.world.min[1], c.world.max[1], step) {
        marks.push_str(&format!("M{} {}h-5", num(left), num(c.y(y))));
        text.push_str(&format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
            num(left - 8.0),
            num(c.y(y) + 4.0),
            metres(y, step)
        ));
    }
    out.push_str(&format!(
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#616161\"/>\n",
        num(c.left),
        num(c.top),
        num(c.width()),
        num(c.height())
    ));
    out.push_str(&format!("<path d=\"{marks}\" stroke=\"#616161\" fill=\"none\"/>\n"));
    out.push_str(&format!("<g font-size=\"11\" fill=\"#424242\">{text}\n"));
    out.push_str(&format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">x (m)</text><text x=\"{}\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 {} {})\">y (m)</text></g>\n",
        num(c.left + c.width() / 2.0),
        num(bottom + 36.0),
        num(left - 46.0),
        num(c.top + c.height() / 2.0),
        num(left - 46.0),
        num(c.top + c.height() / 2.0)
    ));
}

/// The smallest round tick spacing at least `min_px` apart, m.
fn tick_step(px_per_m: f64, min_px: f64) -> f64 {
    const STEPS: [f64; 14] = [0.01, 0.02, 0.05, 0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0];
    STEPS.into_iter().find(|s| s * px_per_m >= min_px).unwrap_or(STEPS[STEPS.len() - 1])
}

/// Multiples of `step` in [lo, hi].
fn ticks(lo: f64, hi: f64, step: f64) -> impl Iterator<Item = f64> {
    let (k0, k1) = ((lo / step - 1e-9).ceil() as i64, (hi / step + 1e-9).floor() as i64);
    (k0..=k1).map(move |k| k as f64 * step + 0.0)
}

/// A length in metres with as many decimals as the step needs.
fn metres(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else if (step * 10.0 - (step * 10.0).round()).abs() < 1e-9 {
        1
    } else {
        2
    };
    format!("{:.*}", decimals, v + 0.0)
}

/// Human areas: outlined and lightly filled in the colour of their person type.
fn areas(out: &mut String, c: &Canvas, v: &View, labels: &mut Labels) {
    out.push_str("<g id=\"areas\" stroke-width=\"2\" fill-opacity=\"0.12\">\n");
    for a in &v.cell.file.areas {
        let colour = v.person_colour(&a.human);
        out.push_str(&format!(
            "<polygon points=\"{}\" fill=\"{colour}\" stroke=\"{colour}\"/>\n",
            c.points(&a.polygon)
        ));
    }
    out.push_str("</g>\n");
    for a in &v.cell.file.areas {
        let colour = v.person_colour(&a.human);
        let mut detail = format!("{} · {}", a.human, a.exposure.name());
        if let Some([t0, t1]) = a.during_s {
            detail.push_str(&format!(" · {t0:.2}–{t1:.2} s"));
        }
        let lines = [Line::new(a.name.as_str(), 12.0, true, colour), Line::new(detail, 10.0, false, colour)];
        let b = c.rect(&bounding_rect(&a.polygon));
        let h = 12.0 * 1.2 + 10.0 * 1.2;
        let candidates = [
            (b.cx(), b.y0 + h / 2.0 + 3.0),
            (b.cx(), b.y1 - h / 2.0 - 3.0),
            (b.cx(), b.y0 - h / 2.0 - 2.0),
            (b.cx(), b.y1 + h / 2.0 + 2.0),
            (b.cx(), b.cy()),
        ];
        labels.add(&lines, &candidates, false);
    }
}

/// Components: grey solids with their names, turned upright in tall, narrow shapes.
fn components(out: &mut String, c: &Canvas, v: &View, labels: &mut Labels) {
    out.push_str(&format!(
        "<g id=\"components\" fill=\"{COMPONENT_FILL}\" stroke=\"{COMPONENT_STROKE}\" stroke-width=\"1.2\">\n"
    ));
    for comp in &v.cell.components {
        match &comp.shape {
            ComponentShape::Cuboid(b) => {
                let r = c.rect(&FloorRect { min: [b.min_m[0], b.min_m[1]], max: [b.max_m[0], b.max_m[1]] });
                out.push_str(&format!(
                    "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/>\n",
                    num(r.x0),
                    num(r.y0),
                    num(r.w()),
                    num(r.h())
                ));
            }
            ComponentShape::Cylinder(cy) => {
                out.push_str(&format!(
                    "<circle cx=\"{}\" cy=\"{}\" r=\"{}\"/>\n",
                    num(c.x(cy.center_m[0])),
                    num(c.y(cy.center_m[1])),
                    num(c.len(cy.radius_m))
                ));
            }
            ComponentShape::Prism { polygon, .. } => {
                out.push_str(&format!("<polygon points=\"{}\"/>\n", c.points(polygon)));
            }
        }
    }
    out.push_str("</g>\n");
    for comp in &v.cell.components {
        let b = c.rect(&comp.floor_rect());
        let line = Line::new(comp.name.as_str(), 11.0, false, "#212121");
        // Upright only in clearly tall shapes: a name a little wider than a squarish
        // shape reads better level, overhanging its edges.
        let upright = line.width() > b.w() - 4.0 && b.h() > 1.5 * b.w();
        let offset = if upright { line.width() / 2.0 + 4.0 } else { 0.0 };
        // Inside the shape first; just outside its lower or upper edge where the
        // robot's sweep covers it.
        let candidates = if upright {
            [
                (b.cx(), b.cy()),
                (b.cx(), b.y0 + offset),
                (b.cx(), b.y1 - offset),
                (b.cx(), b.y1 + 9.0),
                (b.cx(), b.y0 - 9.0),
            ]
        } else {
            [(b.cx(), b.cy()), (b.cx(), b.y0 + 9.0), (b.cx(), b.y1 - 9.0), (b.cx(), b.y1 + 9.0), (b.cx(), b.y0 - 9.0)]
        };
        labels.add(&[line], &candidates, upright);
    }
}

/// The worst level per cell as coloured cells, one rectangle per row run.
fn heat_map(out: &mut String, c: &Canvas, worst: &[u8]) {
    out.push_str(&format!("<g id=\"heat\" shape-rendering=\"crispEdges\" fill-opacity=\"{HEAT_OPACITY}\">\n"));
    for r in runs(c.nx, c.ny, |ix, iy| worst[iy * c.nx + ix]) {
        out.push_str(&format!(
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" class=\"r{}\"/>\n",
            num(c.col(r.ix)),
            num(c.row_top(r.iy)),
            num(r.len as f64 * c.cell_px),
            num(c.cell_px),
            r.value.min(5)
        ));
    }
    out.push_str("</g>\n");
}

/// The union of the stopping robot occupancy over the cycle, faintly filled.
fn sweep_fill(out: &mut String, c: &Canvas, sweep: &BitGrid) {
    let mut d = String::new();
    for r in runs(c.nx, c.ny, |ix, iy| u8::from(sweep.get(ix, iy))) {
        d.push_str(&format!(
            "M{} {}h{}v{}h-{}z",
            num(c.col(r.ix)),
            num(c.row_top(r.iy)),
            num(r.len as f64 * c.cell_px),
            num(c.cell_px),
            num(r.len as f64 * c.cell_px)
        ));
    }
    out.push_str(&format!(
        "<path id=\"sweep\" d=\"{d}\" fill=\"{SWEEP_COLOUR}\" fill-opacity=\"0.08\" shape-rendering=\"crispEdges\"/>\n"
    ));
}

/// The sweep's boundary, drawn over the heat map so the robot's reach stays visible.
fn sweep_outline(out: &mut String, c: &Canvas, sweep: &BitGrid) {
    out.push_str(&format!(
        "<path d=\"{}\" fill=\"none\" stroke=\"{SWEEP_COLOUR}\" stroke-width=\"1.6\" stroke-dasharray=\"7 3\" stroke-linecap=\"square\"/>\n",
        outline(c, sweep)
    ));
}

/// The boundary of a cell set as merged horizontal and vertical segments.
fn outline(c: &Canvas, bits: &BitGrid) -> String {
    let set = |ix: isize, iy: isize| {
        ix >= 0 && iy >= 0 && (ix as usize) < c.nx && (iy as usize) < c.ny && bits.get(ix as usize, iy as usize)
    };
    let mut d = String::new();
    // Horizontal edge k lies between rows k-1 and k.
    for k in 0..=c.ny as isize {
        let y = c.top + c.height() - k as f64 * c.cell_px;
        let edge = |ix: usize| u8::from(set(ix as isize, k) != set(ix as isize, k - 1));
        for r in runs(c.nx, 1, |ix, _| edge(ix)) {
            d.push_str(&format!("M{} {}H{}", num(c.col(r.ix)), num(y), num(c.col(r.ix + r.len))));
        }
    }
    // Vertical edge k lies between columns k-1 and k.
    for k in 0..=c.nx as isize {
        let x = c.left + k as f64 * c.cell_px;
        let edge = |iy: usize| u8::from(set(k, iy as isize) != set(k - 1, iy as isize));
        for r in runs(c.ny, 1, |iy, _| edge(iy)) {
            // Row iy's top edge is above its bottom: a run of rows spans from the
            // top of the highest row to the bottom of the lowest.
            d.push_str(&format!(
                "M{} {}V{}",
                num(x),
                num(c.row_top(r.ix + r.len - 1)),
                num(c.row_top(r.ix) + c.cell_px)
            ));
        }
    }
    d
}

/// Mandatory access areas: hatched, dashed outline, labelled at their centre.
fn mandatory_access(out: &mut String, c: &Canvas, v: &View, labels: &mut Labels) {
    out.push_str(&format!(
        "<g id=\"mhaa\" fill=\"url(#hatch)\" stroke=\"{MHAA_COLOUR}\" stroke-width=\"1.4\" stroke-dasharray=\"4 3\">\n"
    ));
    for m in &v.cell.file.mandatory_access {
        out.push_str(&format!("<polygon points=\"{}\"/>\n", c.points(&m.polygon)));
    }
    out.push_str("</g>\n");
    for (k, m) in v.cell.file.mandatory_access.iter().enumerate() {
        let blocked = v.assessment.mhaa_blocked.iter().filter(|&&(i, _)| i == k).count();
        let mut lines = vec![
            Line::new(m.name.as_str(), 11.0, true, "#212121"),
            Line::new("mandatory access", 9.0, false, "#212121"),
        ];
        if blocked > 0 {
            lines.push(Line::new(
                format!("blocked at {}", crate::text::count(blocked, "frame", "frames")),
                9.0,
                true,
                REJECTED_COLOUR,
            ));
        }
        let b = c.rect(&bounding_rect(&m.polygon));
        labels.add(
            &lines,
            &[(b.cx(), b.cy()), (b.cx(), b.y0 + 16.0), (b.cx(), b.y1 - 16.0), (b.cx(), b.y1 + 18.0)],
            false,
        );
    }
}

/// The TCP path over the cycle with a dot per frame, arrows for the direction of
/// travel, its start, and the robot base.
fn tcp_path(out: &mut String, c: &Canvas, v: &View, labels: &mut Labels) {
    let pts: Vec<FloorPoint> = v.scene.tcp_pos.iter().map(|p| [p.x, p.y]).collect();
    let base = [v.scene.base.translation.x, v.scene.base.translation.y];
    let (bx, by) = (c.x(base[0]), c.y(base[1]));
    out.push_str("<g id=\"tcp\">\n");
    if let Some(&first) = pts.first() {
        let element = if v.scene.cycle { "polygon" } else { "polyline" };
        out.push_str(&format!(
            "<{element} points=\"{}\" fill=\"none\" stroke=\"{TCP_COLOUR}\" stroke-width=\"1.5\" stroke-linejoin=\"round\"/>\n",
            c.points(&pts)
        ));
        let step = pts.len().div_ceil(MAX_TCP_DOTS).max(1);
        let mut dots = String::new();
        for p in pts.iter().step_by(step) {
            dots.push_str(&format!("M{} {}h0", num(c.x(p[0])), num(c.y(p[1]))));
        }
        out.push_str(&format!(
            "<path d=\"{dots}\" stroke=\"{TCP_COLOUR}\" stroke-width=\"4\" stroke-linecap=\"round\"/>\n"
        ));
        let (sx, sy) = (c.x(first[0]), c.y(first[1]));
        out.push_str(&format!(
            "<circle cx=\"{}\" cy=\"{}\" r=\"4.5\" fill=\"#ffffff\" stroke=\"{TCP_COLOUR}\" stroke-width=\"2\"/>\n",
            num(sx),
            num(sy)
        ));
        out.push_str(&direction_arrows(c, &pts, v.scene.cycle));
        let start = [Line::new("TCP t = 0", 10.0, false, TCP_COLOUR)];
        let w = start[0].width() / 2.0 + 8.0;
        labels.add(
            &start,
            &[(sx + w, sy - 10.0), (sx - w, sy - 10.0), (sx + w, sy + 12.0), (sx - w, sy + 12.0)],
            false,
        );
    }
    out.push_str(&format!(
        "<circle cx=\"{}\" cy=\"{}\" r=\"7\" fill=\"#ffffff\" stroke=\"{TCP_COLOUR}\" stroke-width=\"1.6\"/><path d=\"M{} {}h14M{} {}v14\" stroke=\"{TCP_COLOUR}\" stroke-width=\"1.6\"/>\n",
        num(bx),
        num(by),
        num(bx - 7.0),
        num(by),
        num(bx),
        num(by - 7.0)
    ));
    out.push_str("</g>\n");
    let base_label = [Line::new("robot base", 10.0, false, TCP_COLOUR)];
    let w = base_label[0].width() / 2.0 + 11.0;
    labels.add(&base_label, &[(bx, by + 17.0), (bx, by - 17.0), (bx + w, by), (bx - w, by)], false);
}

/// Arrowheads pointing the way the TCP moves: one on the longest frame-to-frame
/// step of each part of the cycle, where an arrow fits between the dots, so an
/// outward and a return stroke that run side by side can be told apart.
fn direction_arrows(c: &Canvas, pts: &[FloorPoint], cycle: bool) -> String {
    let px: Vec<(f64, f64)> = pts.iter().map(|p| (c.x(p[0]), c.y(p[1]))).collect();
    let steps = if cycle { px.len() } else { px.len().saturating_sub(1) };
    let per_part = steps.div_ceil(TCP_ARROWS).max(1);
    let step = |i: usize| (px[i], px[(i + 1) % px.len()]);
    let mut d = String::new();
    for part in (0..steps).step_by(per_part) {
        let longest = (part..(part + per_part).min(steps)).map(step).max_by(|a, b| seg_len(a).total_cmp(&seg_len(b)));
        let Some(((x0, y0), (x1, y1))) = longest.filter(|s| seg_len(s) >= MIN_ARROW_STEP_PX) else {
            continue;
        };
        let l = (x1 - x0).hypot(y1 - y0);
        let (ux, uy) = ((x1 - x0) / l, (y1 - y0) / l);
        // Centred on the step: tip 5.5 px ahead of the middle, 11 px long, 5 px half-width.
        let (tx, ty) = ((x0 + x1) / 2.0 + ux * 5.5, (y0 + y1) / 2.0 + uy * 5.5);
        let (bx, by) = (tx - ux * 11.0, ty - uy * 11.0);
        d.push_str(&format!(
            "M{} {}L{} {}L{} {}z",
            num(tx),
            num(ty),
            num(bx - uy * 5.0),
            num(by + ux * 5.0),
            num(bx + uy * 5.0),
            num(by - ux * 5.0)
        ));
    }
    format!("<path d=\"{d}\" fill=\"{TCP_COLOUR}\" stroke=\"#ffffff\" stroke-width=\"0.8\"/>\n")
}

fn seg_len(s: &((f64, f64), (f64, f64))) -> f64 {
    (s.1.0 - s.0.0).hypot(s.1.1 - s.0.1)
}

/// The cell name, the verdict and what the picture shows.
fn title(out: &mut String, v: &View) {
    let (max, acc) = (v.assessment.max_risk, v.model.acceptable);
    let above = v.assessment.hazards.iter().filter(|h| h.worst.level > acc).count();
    let mut verdict = if max > acc {
        format!(
            "NOT ACCEPTED — highest risk level {max} > acceptable {acc} ({above} of {} hazards above)",
            v.assessment.hazards.len()
        )
    } else {
        format!("highest risk level {max} ≤ acceptable {acc}")
    };
    if !v.assessment.mhaa_blocked.is_empty() {
        verdict.push_str(if max > acc {
            "; mandatory access blocked"
        } else {
            " — NOT ACCEPTED: mandatory access blocked"
        });
    } else if v.accepted() {
        verdict = format!("ACCEPTED — {verdict}");
    }
    let colour = if v.accepted() { ACCEPTED_COLOUR } else { REJECTED_COLOUR };
    let s = v.scene;
    let g = &s.grid;
    out.push_str(&format!(
        "<text x=\"{MARGIN_LEFT_PX}\" y=\"30\" font-size=\"20\" font-weight=\"bold\" fill=\"#212121\">{} — {}</text>\n",
        esc(&v.cell.file.name),
        esc(v.heading)
    ));
    out.push_str(&format!(
        "<text x=\"{MARGIN_LEFT_PX}\" y=\"54\" font-size=\"14\" font-weight=\"bold\" fill=\"{colour}\">{}</text>\n",
        esc(&verdict)
    ));
    out.push_str(&format!(
        "<text x=\"{MARGIN_LEFT_PX}\" y=\"74\" font-size=\"11\" fill=\"#616161\">grid {} × {} cells of {} m · {}, Δt {:.3} s{} · heat map: worst risk level per cell over all frames</text>\n",
        g.nx,
        g.ny,
        g.cell_m,
        crate::text::count(s.frames(), "frame", "frames"),
        s.frame_dt_s,
        if s.cycle { " (cycle)" } else { "" }
    ));
}

/// The caption of a risk level's legend row: the level, its acceptability and the
/// number of cells it is the worst of.
fn level_caption(level: u8, acceptable: u8, cells: usize) -> String {
    let verdict = if level > acceptable { "unacceptable" } else { "acceptable" };
    format!("level {level} — {verdict} · {cells} cell{}", if cells == 1 { "" } else { "s" })
}

/// Prevention measures, numbered as in the report.
fn measures(out: &mut String, c: &Canvas, v: &View, labels: &mut Labels) {
    if v.measures.is_empty() {
        return;
    }
    out.push_str("<g id=\"measures\">\n");
    for (i, m) in v.measures.iter().enumerate() {
        let (text, anchor) = match m {
            Measure::PhysicalBarrier(b) => {
                out.push_str(&format!(
                    "<polyline points=\"{}\" fill=\"none\" stroke=\"{FENCE_COLOUR}\" stroke-width=\"{}\" stroke-linecap=\"square\"/>\n",
                    c.points(&b.points),
                    num(c.len(v.cell.file.measures.physical_barrier.thickness_m).max(3.0))
                ));
                (format!("{} fence", i + 1), b.points[0])
            }
            Measure::DetectionBarrier(b) => {
                out.push_str(&format!(
                    "<polyline points=\"{}\" fill=\"none\" stroke=\"{CURTAIN_COLOUR}\" stroke-width=\"3\" stroke-dasharray=\"8 4\"/>\n",
                    c.points(&b.points)
                ));
                (format!("{} light curtain {:.2}–{:.2} s", i + 1, b.active_s[0], b.active_s[1]), b.points[0])
            }
            Measure::TcpZone(z) => {
                let r = c.rect(&FloorRect { min: [z.min_m[0], z.min_m[1]], max: [z.max_m[0], z.max_m[1]] });
                out.push_str(&format!(
                    "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{ZONE_COLOUR}\" fill-opacity=\"0.10\" stroke=\"{ZONE_COLOUR}\" stroke-width=\"2\"/>\n",
                    num(r.x0), num(r.y0), num(r.w()), num(r.h())
                ));
                (format!("{} TCP zone", i + 1), [z.min_m[0], z.max_m[1]])
            }
        };
        let (x, y) = (c.x(anchor[0]), c.y(anchor[1]));
        let line = [Line::new(text, 10.0, true, MEASURE_LABEL_COLOUR)];
        let w = line[0].width() / 2.0 + 6.0;
        labels.add(&line, &[(x + w, y - 10.0), (x - w, y - 10.0), (x + w, y + 12.0), (x - w, y + 12.0)], false);
    }
    out.push_str("</g>\n");
}

/// The legend at (x, y) down to the returned bottom edge, px.
fn legend(out: &mut String, x: f64, y: f64, c: &Canvas, v: &View, worst: &[u8]) -> f64 {
    let mut l = LegendWriter { out, x, y };
    l.heading("Worst risk per cell (all frames)");
    let acc = v.model.acceptable;
    for level in (1..=5u8).rev() {
        let cells = worst.iter().filter(|&&w| w.min(5) == level).count();
        let swatch =
            format!("<rect width=\"16\" height=\"12\" y=\"-10\" class=\"r{level}\" fill-opacity=\"{HEAT_OPACITY}\"/>");
        l.row(&swatch, &level_caption(level, acc, cells));
        if level == acc + 1 {
            l.acceptable_line(acc);
        }
    }
    if acc >= 5 {
        l.acceptable_line(acc);
    }
    l.gap();
    l.heading("Human areas (person type)");
    let types = &v.cell.file.humans.types;
    for (name, t) in types.iter().filter(|(n, _)| v.cell.file.areas.iter().any(|a| &a.human == *n)) {
        let colour = v.person_colour(name);
        let swatch = format!(
            "<rect width=\"16\" height=\"12\" y=\"-10\" fill=\"{colour}\" fill-opacity=\"0.12\" stroke=\"{colour}\" stroke-width=\"2\"/>"
        );
        l.row(&swatch, &format!("{name} ({})", if t.aware { "aware" } else { "not aware" }));
    }
    l.row(
        &format!("<rect width=\"16\" height=\"12\" y=\"-10\" fill=\"url(#hatch)\" stroke=\"{MHAA_COLOUR}\" stroke-width=\"1.2\" stroke-dasharray=\"4 3\"/>"),
        "mandatory access area (MHAA)",
    );
    l.gap();
    l.heading("Workstation and robot");
    l.row(
        &format!(
            "<rect width=\"16\" height=\"12\" y=\"-10\" fill=\"{COMPONENT_FILL}\" stroke=\"{COMPONENT_STROKE}\"/>"
        ),
        "component",
    );
    l.row(
        &format!("<rect width=\"16\" height=\"12\" y=\"-10\" fill=\"{SWEEP_COLOUR}\" fill-opacity=\"0.08\" stroke=\"{SWEEP_COLOUR}\" stroke-width=\"1.6\" stroke-dasharray=\"7 3\"/>"),
        "stopping robot sweep (all frames)",
    );
    l.row(
        &format!("<path d=\"M0 -4h16\" stroke=\"{TCP_COLOUR}\" stroke-width=\"1.5\"/><path d=\"M3 -4h0M13 -4h0\" stroke=\"{TCP_COLOUR}\" stroke-width=\"4\" stroke-linecap=\"round\"/>"),
        "TCP path, a dot per frame",
    );
    l.row(
        &format!("<circle cx=\"8\" cy=\"-4\" r=\"4.5\" fill=\"#ffffff\" stroke=\"{TCP_COLOUR}\" stroke-width=\"2\"/>"),
        "TCP at t = 0; arrows: direction of travel",
    );
    l.row(
        &format!("<circle cx=\"8\" cy=\"-4\" r=\"7\" fill=\"#ffffff\" stroke=\"{TCP_COLOUR}\" stroke-width=\"1.6\"/><path d=\"M1 -4h14M8 -11v14\" stroke=\"{TCP_COLOUR}\" stroke-width=\"1.6\"/>"),
        "robot base",
    );
    if !v.measures.is_empty() {
        l.gap();
        l.heading("Prevention measures");
        l.row(
            &format!("<path d=\"M0 -4h16\" stroke=\"{FENCE_COLOUR}\" stroke-width=\"4\"/>"),
            "fence (physical barrier)",
        );
        l.row(
            &format!("<path d=\"M0 -4h16\" stroke=\"{CURTAIN_COLOUR}\" stroke-width=\"3\" stroke-dasharray=\"8 4\"/>"),
            "light curtain (detection barrier)",
        );
        l.row(
            &format!("<rect width=\"16\" height=\"12\" y=\"-10\" fill=\"{ZONE_COLOUR}\" fill-opacity=\"0.10\" stroke=\"{ZONE_COLOUR}\" stroke-width=\"2\"/>"),
            "TCP speed-monitoring zone",
        );
    }
    l.gap();
    l.scale_bar(c);
    l.y
}

/// Writes legend rows top to bottom.
struct LegendWriter<'a> {
    out: &'a mut String,
    x: f64,
    y: f64,
}

impl LegendWriter<'_> {
    fn heading(&mut self, text: &str) {
        self.y += 14.0;
        self.out.push_str(&format!(
            "<text x=\"{}\" y=\"{}\" font-size=\"12\" font-weight=\"bold\" fill=\"#212121\">{}</text>\n",
            num(self.x),
            num(self.y),
            esc(text)
        ));
        self.y += 8.0;
    }
    fn row(&mut self, swatch: &str, caption: &str) {
        self.y += 18.0;
        self.out.push_str(&format!(
            "<g transform=\"translate({} {})\">{swatch}<text x=\"24\" font-size=\"11\" fill=\"#212121\">{}</text></g>\n",
            num(self.x),
            num(self.y),
            esc(caption)
        ));
    }
    fn acceptable_line(&mut self, acc: u8) {
        self.y += 10.0;
        self.out.push_str(&format!(
            "<path d=\"M{} {}h{}\" stroke=\"{REJECTED_COLOUR}\" stroke-width=\"1.2\" stroke-dasharray=\"5 3\"/><text x=\"{}\" y=\"{}\" font-size=\"9\" fill=\"{REJECTED_COLOUR}\">above unacceptable · below acceptable (up to level {acc})</text>\n",
            num(self.x),
            num(self.y - 2.0),
            num(LEGEND_WIDTH_PX - 24.0),
            num(self.x + 24.0),
            num(self.y + 8.0)
        ));
        self.y += 6.0;
    }
    fn gap(&mut self) {
        self.y += 14.0;
    }
    /// A bar of alternating halves, the longest round length that fits.
    fn scale_bar(&mut self, c: &Canvas) {
        const LENGTHS: [f64; 12] = [0.01, 0.02, 0.05, 0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0];
        let m = LENGTHS.into_iter().rev().find(|l| c.len(*l) <= MAX_SCALE_BAR_PX).unwrap_or(LENGTHS[0]);
        let (w, x, y) = (c.len(m), self.x, self.y + 14.0);
        self.out.push_str(&format!(
            "<g id=\"scale\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"6\" fill=\"#212121\"/><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"6\" fill=\"#ffffff\" stroke=\"#212121\"/>",
            num(x),
            num(y),
            num(w / 2.0),
            num(x + w / 2.0),
            num(y),
            num(w / 2.0)
        ));
        self.out.push_str(&format!(
            "<text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"middle\">0</text><text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"middle\">{}</text><text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"middle\">{} m</text></g>\n",
            num(x),
            num(y + 18.0),
            num(x + w / 2.0),
            num(y + 18.0),
            metres(m / 2.0, m / 2.0),
            num(x + w),
            num(y + 18.0),
            metres(m, m)
        ));
        self.y = y + 22.0;
    }
}

/// The document around the drawn body: size, styles, patterns.
fn document(width: f64, height: f64, v: &View, body: &str) -> String {
    let (w, h) = (num(width.ceil()), num(height.ceil()));
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"{FONT_FAMILY}\">\n<title>{} — riskrl top view</title>\n<defs>\n<style>\n",
        esc(&v.cell.file.name)
    );
    for (k, colour) in LEVEL_COLOURS.iter().enumerate() {
        s.push_str(&format!(".r{}{{fill:{colour}}}\n", k + 1));
    }
    s.push_str(".halo{stroke:#ffffff;stroke-width:3;stroke-linejoin:round;paint-order:stroke}\n</style>\n");
    s.push_str(&format!(
        "<pattern id=\"hatch\" width=\"6\" height=\"6\" patternUnits=\"userSpaceOnUse\" patternTransform=\"rotate(45)\"><path d=\"M0 0V6\" stroke=\"{MHAA_COLOUR}\" stroke-width=\"1.2\" stroke-opacity=\"0.55\"/></pattern>\n</defs>\n"
    ));
    s.push_str(&format!("<rect width=\"{w}\" height=\"{h}\" fill=\"#fafafa\"/>\n"));
    s.push_str(body);
    s.push_str("</svg>\n");
    s
}

/// One point of a training run's learning curve (`riskrl train`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    pub steps: f64,
    /// Mean and max episodic return over the last episodes (1000 in `train`).
    pub return_mean: f64,
    pub return_max: f64,
    /// Share of those episodes that ended in success, 0..1.
    pub success_rate: f64,
}

/// A round spacing (1, 2 or 5 × 10^k) that puts at most `max_ticks` ticks on `span`.
fn round_step(span: f64, max_ticks: f64) -> f64 {
    let raw = (span / max_ticks).max(1e-12);
    let base = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * base).find(|s| *s >= raw).unwrap_or(10.0 * base)
}

/// The learning curve as the paper's Figure 5 draws it: mean and max episodic return
/// over the last episodes against environment steps (top), and the success rate
/// (bottom).
pub fn learning_curve(title: &str, points: &[CurvePoint]) -> String {
    const W: f64 = 720.0;
    const LEFT: f64 = 72.0;
    const RIGHT: f64 = 24.0;
    const TOP: f64 = 64.0;
    const PANEL: f64 = 220.0;
    const GAP: f64 = 48.0;
    const BOTTOM: f64 = 56.0;
    let h = TOP + PANEL + GAP + PANEL + BOTTOM;
    let pw = W - LEFT - RIGHT;
    let max_steps = points.iter().map(|p| p.steps).fold(1.0, f64::max);
    let finite = |v: f64| v.is_finite().then_some(v);
    let (mut lo, mut hi) = points
        .iter()
        .flat_map(|p| [finite(p.return_mean), finite(p.return_max)])
        .flatten()
        .fold((0.0f64, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if hi - lo < 1e-9 {
        hi = lo + 1.0;
    }
    let r_step = round_step(hi - lo, 5.0);
    (lo, hi) = ((lo / r_step).floor() * r_step, (hi / r_step).ceil() * r_step);
    let x = |s: f64| LEFT + s / max_steps * pw;
    let y_return = |v: f64| TOP + (hi - v) / (hi - lo) * PANEL;
    let top2 = TOP + PANEL + GAP;
    let y_rate = |v: f64| top2 + (1.0 - v.clamp(0.0, 1.0)) * PANEL;
    let path = |f: &dyn Fn(&CurvePoint) -> Option<(f64, f64)>| {
        let mut d = String::new();
        for (px, py) in points.iter().filter_map(f) {
            d.push_str(&format!("{}{} {}", if d.is_empty() { "M" } else { " L" }, num(px), num(py)));
        }
        d
    };
    let mean = path(&|p| finite(p.return_mean).map(|v| (x(p.steps), y_return(v))));
    let max = path(&|p| finite(p.return_max).map(|v| (x(p.steps), y_return(v))));
    let rate = path(&|p| finite(p.success_rate).map(|v| (x(p.steps), y_rate(v))));
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{h}\" viewBox=\"0 0 {W} {h}\" font-family=\"{FONT_FAMILY}\">\n<title>{} — learning curve</title>\n<rect width=\"{W}\" height=\"{h}\" fill=\"#fafafa\"/>\n<text x=\"{LEFT}\" y=\"28\" font-size=\"16\" font-weight=\"bold\" fill=\"#212121\">{} — learning curve</text>\n<text x=\"{LEFT}\" y=\"46\" font-size=\"11\" fill=\"#616161\">episodic return over the last 1000 episodes: mean (dark), max (light); success rate below</text>\n",
        esc(title),
        esc(title)
    );
    let x_step = round_step(max_steps, 6.0);
    for t in ticks(0.0, max_steps, x_step) {
        for (y0, label) in [(TOP, false), (top2, true)] {
            s.push_str(&format!(
                "<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\" stroke=\"#e0e0e0\"/>\n",
                num(x(t)),
                num(y0),
                num(y0 + PANEL)
            ));
            if label {
                s.push_str(&format!(
                    "<text x=\"{}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\">{}</text>\n",
                    num(x(t)),
                    num(y0 + PANEL + 16.0),
                    crate::text::number(t)
                ));
            }
        }
    }
    let horizontal = |s: &mut String, y: f64, label: String| {
        s.push_str(&format!(
            "<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\" stroke=\"#e0e0e0\"/><text x=\"{3}\" y=\"{4}\" font-size=\"11\" text-anchor=\"end\">{5}</text>\n",
            num(LEFT),
            num(y),
            num(LEFT + pw),
            num(LEFT - 6.0),
            num(y + 4.0),
            label
        ));
    };
    for v in ticks(lo, hi, r_step) {
        horizontal(&mut s, y_return(v), crate::text::number(v));
    }
    for k in 0..=4 {
        horizontal(&mut s, y_rate(k as f64 / 4.0), format!("{} %", k * 25));
    }
    for y0 in [TOP, top2] {
        s.push_str(&format!(
            "<rect x=\"{LEFT}\" y=\"{}\" width=\"{}\" height=\"{PANEL}\" fill=\"none\" stroke=\"#616161\"/>\n",
            num(y0),
            num(pw)
        ));
    }
    s.push_str(&format!(
        "<path id=\"return-max\" d=\"{max}\" fill=\"none\" stroke=\"#90caf9\" stroke-width=\"1.5\"/>\n<path id=\"return-mean\" d=\"{mean}\" fill=\"none\" stroke=\"#1565c0\" stroke-width=\"2\"/>\n<path id=\"success-rate\" d=\"{rate}\" fill=\"none\" stroke=\"{ACCEPTED_COLOUR}\" stroke-width=\"2\"/>\n"
    ));
    s.push_str(&format!(
        "<text x=\"{}\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\">environment steps</text>\n",
        num(LEFT + pw / 2.0),
        num(h - 14.0)
    ));
    for (y0, label) in [(TOP, "return"), (top2, "success")] {
        let mid = num(y0 + PANEL / 2.0);
        s.push_str(&format!(
            "<text x=\"16\" y=\"{mid}\" font-size=\"12\" text-anchor=\"middle\" transform=\"rotate(-90 16 {mid})\">{label}</text>\n"
        ));
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::sync::OnceLock;

    use super::*;
    use crate::risk::{Conditions, assess};

    struct Fixture {
        cell: Cell,
        scene: Scene,
        model: RiskModel,
        assessment: Assessment,
    }

    fn build(cell: Cell) -> Fixture {
        let scene = Scene::build(&cell).expect("scene");
        let model = RiskModel::new(&cell, &scene).expect("model");
        let assessment = assess(&scene, &model, &Conditions::baseline(&cell, &scene));
        Fixture { cell, scene, model, assessment }
    }

    fn example_path() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/workspace-sharing/cell.yaml")
    }

    /// The workspace-sharing example, assessed once for all tests.
    fn workspace_sharing() -> &'static Fixture {
        static F: OnceLock<Fixture> = OnceLock::new();
        F.get_or_init(|| build(Cell::load(&example_path()).expect("example cell")))
    }

    fn render(f: &Fixture) -> String {
        top_view(&f.cell, &f.scene, &f.model, &f.assessment)
    }

    /// Checks that tags nest, that `&` only starts an entity and that no stray `<`
    /// or `>` is in text: enough of XML to catch unescaped names and broken layers.
    fn check_well_formed(doc: &str) -> Result<(), String> {
        let mut stack: Vec<&str> = Vec::new();
        let mut rest = doc;
        while let Some(open) = rest.find('<') {
            check_text(&rest[..open])?;
            let close = rest[open..].find('>').ok_or("unclosed tag")? + open;
            let tag = &rest[open + 1..close];
            if tag.contains('<') {
                return Err(format!("`<` inside tag `{tag}`"));
            }
            check_text(tag)?;
            if let Some(name) = tag.strip_prefix('/') {
                match stack.pop() {
                    Some(top) if top == name => {}
                    other => return Err(format!("`</{name}>` closes {other:?}")),
                }
            } else if !tag.ends_with('/') {
                stack.push(tag.split_whitespace().next().ok_or("empty tag")?);
            }
            rest = &rest[close + 1..];
        }
        check_text(rest)?;
        if stack.is_empty() { Ok(()) } else { Err(format!("unclosed: {stack:?}")) }
    }

    fn check_text(t: &str) -> Result<(), String> {
        if t.contains('>') {
            return Err(format!("stray `>` in `{t}`"));
        }
        for (i, _) in t.match_indices('&') {
            let entity = &t[i..];
            if !["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"].iter().any(|e| entity.starts_with(e)) {
                return Err(format!("bare `&` in `{t}`"));
            }
        }
        Ok(())
    }

    /// The text between `<g id="ID"` and its `</g>` (layer groups do not nest).
    fn group<'a>(doc: &'a str, id: &str) -> &'a str {
        let start = doc.find(&format!("<g id=\"{id}\"")).unwrap_or_else(|| panic!("no group {id}"));
        let end = doc[start..].find("</g>").expect("group closed") + start;
        &doc[start..end]
    }

    fn attr(tag: &str, name: &str) -> f64 {
        let key = format!(" {name}=\"");
        let start = tag.find(&key).unwrap_or_else(|| panic!("no {name} in {tag}")) + key.len();
        let end = tag[start..].find('"').expect("closed attribute") + start;
        tag[start..end].parse().expect("number")
    }

    /// Cells drawn per level in the heat map, from the rectangles' widths.
    fn heat_cells(doc: &str, cell_px: f64) -> [usize; 6] {
        let mut n = [0; 6];
        for rect in group(doc, "heat").split("<rect").skip(1) {
            let level: usize = rect.split("class=\"r").nth(1).and_then(|s| s[..1].parse().ok()).expect("level class");
            let cells = attr(rect, "width") / cell_px;
            assert!((cells - cells.round()).abs() < 1e-6, "run of {cells} cells");
            assert!((attr(rect, "height") - cell_px).abs() < 1e-6);
            n[level] += cells.round() as usize;
        }
        n
    }

    #[test]
    fn top_view_is_a_well_formed_svg_naming_everything() {
        let f = workspace_sharing();
        let doc = render(f);
        assert!(doc.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""), "{}", &doc[..80]);
        assert!(doc.trim_end().ends_with("</svg>"));
        check_well_formed(&doc).expect("well-formed");
        let labels = group(&doc, "labels");
        for name in f
            .cell
            .components
            .iter()
            .map(|c| &c.name)
            .chain(f.cell.file.areas.iter().map(|a| &a.name))
            .chain(f.cell.file.mandatory_access.iter().map(|m| &m.name))
        {
            assert!(labels.contains(&format!(">{}</tspan>", esc(name))), "no label {name}");
        }
        for a in &f.cell.file.areas {
            assert!(labels.contains(&a.human), "no person type {}", a.human);
        }
        assert!(doc.contains(&esc(&f.cell.file.name)));
        assert!(doc.contains(&format!("highest risk level {}", f.assessment.max_risk)));
        // A 64 × 64 grid stays far below a few hundred KB.
        assert!(doc.len() < 150_000, "{} bytes", doc.len());
    }

    #[test]
    fn heat_map_draws_each_risky_cell_once_in_its_level() {
        let f = workspace_sharing();
        let doc = render(f);
        let worst = worst_per_cell(f.scene.grid.len(), &f.assessment.r_grid);
        let mut expected = [0usize; 6];
        for &w in &worst {
            expected[usize::from(w.min(5))] += 1;
        }
        expected[0] = 0;
        assert!(expected.iter().sum::<usize>() > 0, "the example has risks");
        let canvas = Canvas::for_grid(&f.scene.grid, MARGIN_LEFT_PX, MARGIN_TOP_PX);
        assert_eq!(heat_cells(&doc, canvas.cell_px), expected);
        // The worst level over frames is the worst of every frame.
        assert_eq!(f.assessment.r_grid.len(), f.scene.frames() * worst.len());
        assert_eq!(worst.iter().copied().max(), Some(f.assessment.max_risk));
        for (level, &cells) in expected.iter().enumerate().skip(1) {
            let caption = esc(&level_caption(level as u8, f.model.acceptable, cells));
            assert!(doc.contains(&format!(">{caption}</text>")), "no legend entry `{caption}`");
        }
    }

    #[test]
    fn names_are_escaped() {
        let f = workspace_sharing();
        let mut cell = f.cell.clone();
        cell.file.name = "cell <A&B> \"1\"".into();
        cell.components[0].name = "o'brien & <sons>".into();
        let doc = top_view(&cell, &f.scene, &f.model, &f.assessment);
        check_well_formed(&doc).expect("well-formed");
        assert!(doc.contains("cell &lt;A&amp;B&gt; &quot;1&quot;"));
        assert!(doc.contains(">o&apos;brien &amp; &lt;sons&gt;</tspan>"));
        assert!(!doc.contains("<sons>") && !doc.contains("<A&B>"));
    }

    #[test]
    fn well_formedness_check_catches_broken_documents() {
        assert!(check_well_formed("<svg><g></svg>").is_err());
        assert!(check_well_formed("<svg><text>a & b</text></svg>").is_err());
        assert!(check_well_formed("<svg><text>a > b</text></svg>").is_err());
        assert!(check_well_formed("<svg><g/><text>a &amp; b</text></svg>").is_ok());
    }

    fn grid(n: usize, cell_m: f64) -> Grid {
        Grid { origin_m: [-1.0, 2.0], cell_m, nx: n, ny: n / 2 }
    }

    #[test]
    fn canvas_flips_y_and_uses_whole_pixels_per_cell() {
        let g = grid(64, 0.05);
        let c = Canvas::for_grid(&g, 10.0, 20.0);
        assert_eq!(c.cell_px, 11.0);
        // World lower-left is the canvas' bottom-left; world y up is SVG y down.
        assert_eq!((c.x(-1.0), c.y(2.0)), (10.0, 20.0 + 32.0 * 11.0));
        assert!((c.y(2.0 + 32.0 * 0.05) - 20.0).abs() < 1e-9);
        assert!(c.y(2.5) < c.y(2.4));
        // Row 0 is the bottom row: its top edge is one cell above the bottom.
        assert_eq!(c.row_top(0), c.top + c.height() - c.cell_px);
        assert_eq!(c.row_top(31), c.top);
    }

    #[test]
    fn fine_grids_thin_their_grid_lines() {
        let mut out = String::new();
        let c = Canvas::for_grid(&grid(1000, 0.003), 0.0, 0.0);
        assert!(c.cell_px < 1.0 && (c.width() - PLOT_TARGET_PX).abs() < 1e-9);
        grid_lines(&mut out, &c);
        let lines = group_path(&out, "grid").matches('M').count();
        assert!(lines <= 2 * (PLOT_TARGET_PX / MIN_GRID_LINE_PX) as usize + 4, "{lines} grid lines");
        let mut coarse = String::new();
        grid_lines(&mut coarse, &Canvas::for_grid(&grid(64, 0.05), 0.0, 0.0));
        assert_eq!(group_path(&coarse, "grid").matches('M').count(), 65 + 33);
    }

    fn group_path<'a>(doc: &'a str, id: &str) -> &'a str {
        let start = doc.find(&format!("<path id=\"{id}\" d=\"")).expect("path") + id.len() + 15;
        &doc[start..start + doc[start..].find('"').expect("closed")]
    }

    /// Tip and first base corner of each arrowhead in a `direction_arrows` path.
    fn arrow_tips(svg: &str) -> Vec<[f64; 4]> {
        let d = &svg[svg.find("d=\"").expect("d") + 3..];
        let d = &d[..d.find('"').expect("closed")];
        d.split('M')
            .skip(1)
            .map(|a| {
                let v: Vec<f64> =
                    a.split(['L', ' ', 'z']).filter(|t| !t.is_empty()).map(|t| t.parse().expect("number")).collect();
                [v[0], v[1], v[2], v[3]]
            })
            .collect()
    }

    #[test]
    fn arrows_point_the_way_the_tcp_moves() {
        let c = Canvas::for_grid(&Grid { origin_m: [0.0, 0.0], cell_m: 0.1, nx: 10, ny: 10 }, 0.0, 0.0);
        // Moving +x: the tip is right of the base.
        let east = arrow_tips(&direction_arrows(&c, &[[0.1, 0.5], [0.9, 0.5]], false));
        assert_eq!(east.len(), 1);
        assert!(east[0][0] > east[0][2], "{east:?}");
        // Moving +y (up in the world) points up the page: smaller SVG y.
        let north = arrow_tips(&direction_arrows(&c, &[[0.5, 0.1], [0.5, 0.9]], false));
        assert!(north[0][1] < north[0][3], "{north:?}");
        // A closed square cycle gets one arrow per side, none on a step too short.
        let square = [[0.2, 0.2], [0.8, 0.2], [0.8, 0.8], [0.2, 0.8]];
        assert_eq!(arrow_tips(&direction_arrows(&c, &square, true)).len(), TCP_ARROWS);
        assert!(arrow_tips(&direction_arrows(&c, &[[0.5, 0.5], [0.5001, 0.5]], false)).is_empty());
    }

    #[test]
    fn runs_merge_equal_neighbours_and_skip_zero() {
        let v = [0u8, 2, 2, 3, 0, 0, 1, 1];
        let r = runs(4, 2, |ix, iy| v[iy * 4 + ix]);
        assert_eq!(
            r,
            vec![
                Run { iy: 0, ix: 1, len: 2, value: 2 },
                Run { iy: 0, ix: 3, len: 1, value: 3 },
                Run { iy: 1, ix: 2, len: 2, value: 1 }
            ]
        );
    }

    #[test]
    fn outline_of_a_block_is_its_four_sides() {
        let g = Grid { origin_m: [0.0, 0.0], cell_m: 0.1, nx: 4, ny: 4 };
        let c = Canvas::for_grid(&g, 0.0, 0.0);
        let mut bits = BitGrid::for_grid(&g);
        for (ix, iy) in [(1, 0), (2, 0), (1, 1), (2, 1)] {
            bits.set(ix, iy);
        }
        let d = outline(&c, &bits);
        // Cells are 180 px: the block spans x 180..540, rows 0..1 at y 360..720.
        assert_eq!(d, "M180 720H540M180 360H540M180 360V720M540 360V720");
    }

    #[test]
    fn numbers_and_ticks_are_tidy() {
        assert_eq!(
            (num(1.5), num(-0.0), num(-0.001), num(12.0), num(0.126)),
            ("1.5".into(), "0".into(), "0".into(), "12".into(), "0.13".into())
        );
        let t: Vec<String> = ticks(-1.6, 1.6, 0.5).map(|v| metres(v, 0.5)).collect();
        assert_eq!(t, ["-1.5", "-1.0", "-0.5", "0.0", "0.5", "1.0", "1.5"]);
        assert_eq!(metres(0.25, 0.25), "0.25");
        assert_eq!(tick_step(225.0, MIN_TICK_PX), 0.5);
    }
}
