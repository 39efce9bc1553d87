//! The pieces of a generated layout: floor rectangles, the sides of the robot's
//! mount, components and areas, as the cell file writes them.

use riskrl_core::text::fixed;

/// An axis-aligned floor rectangle, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Rect {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Rect {
    pub(super) fn grown(self, m: f64) -> Rect {
        Rect { x0: self.x0 - m, y0: self.y0 - m, x1: self.x1 + m, y1: self.y1 + m }
    }
    pub(super) fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    pub(super) fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
    pub(super) fn union(&self, o: &Rect) -> Rect {
        Rect { x0: self.x0.min(o.x0), y0: self.y0.min(o.y0), x1: self.x1.max(o.x1), y1: self.y1.max(o.y1) }
    }
    /// The floor distance between two rectangles, m (0 when they touch or overlap).
    pub(super) fn gap_to(&self, o: &Rect) -> f64 {
        let dx = (self.x0 - o.x1).max(o.x0 - self.x1).max(0.0);
        let dy = (self.y0 - o.y1).max(o.y0 - self.y1).max(0.0);
        dx.hypot(dy)
    }
    /// The rectangle spanning `a..b` along `axis` and `c..d` across it.
    pub(super) fn along(axis: Axis, a: f64, b: f64, c: f64, d: f64) -> Rect {
        let (a, b) = (a.min(b), a.max(b));
        let (c, d) = (c.min(d), c.max(d));
        match axis {
            Axis::X => Rect { x0: a, x1: b, y0: c, y1: d },
            Axis::Y => Rect { x0: c, x1: d, y0: a, y1: b },
        }
    }
    /// The coordinate of the rectangle's face towards `side`.
    pub(super) fn face(&self, side: Side) -> f64 {
        match (side.axis, side.sign > 0.0) {
            (Axis::X, true) => self.x1,
            (Axis::X, false) => self.x0,
            (Axis::Y, true) => self.y1,
            (Axis::Y, false) => self.y0,
        }
    }
    /// The rectangle's extent across `side`'s axis.
    pub(super) fn across(&self, side: Side) -> (f64, f64) {
        match side.axis {
            Axis::X => (self.y0, self.y1),
            Axis::Y => (self.x0, self.x1),
        }
    }
    /// The half of the rectangle next to its face towards `side`.
    pub(super) fn half_towards(&self, side: Side) -> Rect {
        let (edge, back) = (self.face(side), self.face(side.opposite()));
        let (c0, c1) = self.across(side);
        Rect::along(side.axis, edge, (edge + back) / 2.0, c0, c1)
    }
    /// The rectangle moved out to `side` so far that its face towards it lies at `to`.
    pub(super) fn with_face(self, side: Side, to: f64) -> Rect {
        let mut r = self;
        match (side.axis, side.sign > 0.0) {
            (Axis::X, true) => r.x1 = to,
            (Axis::X, false) => r.x0 = to,
            (Axis::Y, true) => r.y1 = to,
            (Axis::Y, false) => r.y0 = to,
        }
        r
    }
    pub(super) fn polygon(&self) -> String {
        let p = |x: f64, y: f64| format!("[{}, {}]", m3(x), m3(y));
        format!("[{}, {}, {}, {}]", p(self.x0, self.y0), p(self.x1, self.y0), p(self.x1, self.y1), p(self.x0, self.y1))
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Axis {
    X,
    Y,
}

/// A side of the robot's mount: the axis it faces along and the sign.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Side {
    pub axis: Axis,
    pub sign: f64,
}

impl Side {
    pub(super) fn opposite(self) -> Side {
        Side { axis: self.axis, sign: -self.sign }
    }
    /// How far out on this side a floor point lies.
    pub(super) fn out(self, p: [f64; 2]) -> f64 {
        match self.axis {
            Axis::X => self.sign * p[0],
            Axis::Y => self.sign * p[1],
        }
    }
}

pub(super) const SIDES: [Side; 4] = [
    Side { axis: Axis::X, sign: 1.0 },
    Side { axis: Axis::Y, sign: 1.0 },
    Side { axis: Axis::X, sign: -1.0 },
    Side { axis: Axis::Y, sign: -1.0 },
];

/// How a component is written in the cell file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Shape {
    Box,
    Polygon,
    /// A cylinder on the rectangle's centre, inscribed in it.
    Cylinder,
}

/// A static component: its floor rectangle (a cylinder's bounding square) and top.
#[derive(Debug, Clone)]
pub(super) struct Part {
    pub name: String,
    /// What it is, for the comment in the cell file.
    pub what: &'static str,
    pub rect: Rect,
    pub top_m: f64,
    pub shape: Shape,
}

impl Part {
    pub(super) fn yaml(&self) -> String {
        let r = &self.rect;
        let shape = match self.shape {
            Shape::Box => format!(
                "box: {{ min: [{}, {}, 0.0], max: [{}, {}, {}] }}",
                m3(r.x0),
                m3(r.y0),
                m3(r.x1),
                m3(r.y1),
                m3(self.top_m)
            ),
            Shape::Polygon => format!("polygon: {}, height: {}", r.polygon(), m3(self.top_m)),
            Shape::Cylinder => format!(
                "cylinder: {{ center: [{}, {}], radius: {}, height: {} }}",
                m3((r.x0 + r.x1) / 2.0),
                m3((r.y0 + r.y1) / 2.0),
                m3((r.x1 - r.x0) / 2.0),
                m3(self.top_m)
            ),
        };
        format!("  - {{ name: {}, {shape} }}   # {}\n", self.name, self.what)
    }
}

/// An area where people are expected.
#[derive(Debug, Clone)]
pub(super) struct Area {
    pub name: &'static str,
    pub human: &'static str,
    pub exposure: &'static str,
    pub rect: Rect,
}

/// Metres (and other values) with 3 decimals, never `-0.000`.
pub(super) fn m3(x: f64) -> String {
    fixed(x, 3)
}

/// Grid cell edge of generated cells, m (the examples' 0.05 m).
pub(super) const GRID_CELL_M: f64 = 0.05;

/// `v` down to a whole number of grid cells.
pub(super) fn snap_down(v: f64) -> f64 {
    (v / GRID_CELL_M).floor() * GRID_CELL_M
}

/// `v` up to a whole number of grid cells.
pub(super) fn snap_up(v: f64) -> f64 {
    (v / GRID_CELL_M).ceil() * GRID_CELL_M
}
