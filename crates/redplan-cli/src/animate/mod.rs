//! The arm moving along its seam, as one self-contained HTML page: inline SVG drawn here, a short
//! inline script (player.js) that moves it, no network. A planar arm is drawn in its plane (and,
//! when the seam is small beside the arm, again near the hand); a spatial arm in three
//! orthographic views (top x-y, front x-z, side y-z) at one common scale.
//!
//! The frames are the forward kinematics of the plan's joint angles, linear in q between the
//! written samples, at evenly spaced instants: 60 a second of playback, the playback slowed down
//! by a round factor so that it lasts a few seconds. Between frames the page interpolates the
//! drawn points linearly. Every view exposes its scale and origin as data attributes, so that a
//! reader of the page (a test, a user's script) can turn the drawn pixels back into metres.

mod shapes;

use std::fmt::Write;

use redplan_core::scenario::ArmSpec;
use redplan_core::{Plan, Sample};

pub use shapes::{Obstacle, Shape, obstacles_of};

/// Frames per second of playback.
const FRAME_RATE: f64 = 60.0;
/// The playback is slowed down until it lasts at least this long (s).
const MIN_PLAYBACK: f64 = 4.0;
/// At most this many frames (a long plan's playback interpolates between fewer).
const MAX_FRAMES: usize = 1200;
/// At most this many points of the seam's drawn path.
const MAX_PATH_POINTS: usize = 600;

const MARGIN: f64 = 16.0;
const HEADER: f64 = 58.0;
const CAPTION: f64 = 22.0;
const LEGEND: f64 = 34.0;
const GAP: f64 = 16.0;

/// One orthographic view: the world coordinates it shows, its box on the page and the map from
/// metres to pixels (`x_px = origin.0 + scale * p[axes.0]`, `y_px = origin.1 - scale * p[axes.1]`).
#[derive(Debug, Clone)]
struct View {
    caption: String,
    /// Indices of the world coordinates drawn right and up (0 x, 1 y, 2 z).
    axes: (usize, usize),
    /// Pixels per metre.
    scale: f64,
    /// Where the world origin falls (pixels).
    origin: (f64, f64),
    /// Left, top, width, height (pixels).
    rect: (f64, f64, f64, f64),
}

impl View {
    fn pixel(&self, p: [f64; 3]) -> (f64, f64) {
        (
            self.origin.0 + self.scale * p[self.axes.0],
            self.origin.1 - self.scale * p[self.axes.1],
        )
    }

    /// Left, top, right, bottom (pixels).
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let (x, y, w, h) = self.rect;
        (x, y, x + w, y + h)
    }

    fn axes_name(&self) -> String {
        [self.axes.0, self.axes.1].map(|i| ["x", "y", "z"][i]).concat()
    }
}

/// The arm's points at evenly spaced instants: the base, each joint (origin), the hand or tool
/// point last.
#[derive(Debug, Clone)]
struct Frames {
    t: Vec<f64>,
    points: Vec<Vec<[f64; 3]>>,
}

impl Frames {
    /// The points at `t`, linear between the frames around it (what the page's script does).
    fn at(&self, t: f64) -> Vec<[f64; 3]> {
        let k = self.t.partition_point(|&tk| tk <= t).clamp(1, self.t.len() - 1);
        let (t0, t1) = (self.t[k - 1], self.t[k]);
        let w = if t1 > t0 {
            ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let (a, b) = (&self.points[k - 1], &self.points[k]);
        a.iter()
            .zip(b)
            .map(|(p, q)| std::array::from_fn(|i| p[i] + w * (q[i] - p[i])))
            .collect()
    }
}

/// The page of `plan`'s motion with `obstacles` drawn under the arm; it opens paused at `at`
/// (s, from the plan's first sample) when given, else playing from the start.
pub fn page(plan: &Plan, obstacles: &[Obstacle], at: Option<f64>) -> anyhow::Result<String> {
    crate::figures::check_samples(plan)?;
    let start = plan.samples[0].t;
    let duration = plan.samples[plan.samples.len() - 1].t - start;
    if let Some(t) = at
        && !(0.0..=duration).contains(&t)
    {
        anyhow::bail!(redplan_core::Error::invalid(
            "--at",
            t,
            format!(
                "must be a time within the plan, from 0 to {}",
                redplan_core::error::compact_exact(duration)
            )
        ));
    }
    let slowdown = slowdown(duration);
    let count = ((duration * slowdown * FRAME_RATE).ceil() as usize + 1).clamp(2, MAX_FRAMES);
    let kinematics = Kinematics::of(plan)?;
    let mut frames = Frames {
        t: Vec::with_capacity(count),
        points: Vec::with_capacity(count),
    };
    for k in 0..count {
        let t = duration * k as f64 / (count - 1) as f64;
        frames.t.push(t);
        frames
            .points
            .push(kinematics.points(&q_at(&plan.samples, start + t))?);
    }
    let path: Vec<[f64; 3]> = plan
        .samples
        .iter()
        .map(|s| [s.x, s.y, s.z.unwrap_or(0.0)])
        .collect();
    let path = every_kth(&path, MAX_PATH_POINTS);
    let views = layout(&kinematics, &frames, &path, obstacles);
    Ok(html(&Page {
        plan,
        obstacles,
        frames: &frames,
        path: &path,
        views: &views,
        duration,
        slowdown,
        at,
        dim: kinematics.dim(),
    }))
}

/// The smallest round factor (1, 2 or 5 times a power of ten) that makes the playback last at
/// least [`MIN_PLAYBACK`].
fn slowdown(duration: f64) -> f64 {
    if duration.is_nan() || duration <= 0.0 || duration >= MIN_PLAYBACK {
        return 1.0;
    }
    let need = MIN_PLAYBACK / duration;
    let mut decade = 10f64.powi(need.log10().floor() as i32);
    loop {
        for m in [1.0, 2.0, 5.0] {
            if m * decade >= need * (1.0 - 1e-12) {
                return m * decade;
            }
        }
        decade *= 10.0;
    }
}

/// The joint angles at `t`, linear between the samples around it (a knot written twice, the
/// acceleration's left and right limits, has one q).
fn q_at(samples: &[Sample], t: f64) -> Vec<f64> {
    let k = samples.partition_point(|s| s.t <= t).clamp(1, samples.len() - 1);
    let (a, b) = (&samples[k - 1], &samples[k]);
    let w = if b.t > a.t {
        ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0)
    } else {
        1.0
    };
    a.q.iter().zip(&b.q).map(|(qa, qb)| qa + w * (qb - qa)).collect()
}

/// Forward kinematics of the plan's arm, from the base to the hand.
enum Kinematics<'a> {
    Planar(&'a redplan_core::Arm),
    Spatial(Box<redplan_core::spatial::SpatialArm>),
}

impl<'a> Kinematics<'a> {
    fn of(plan: &'a Plan) -> anyhow::Result<Self> {
        Ok(match &plan.scenario.arm {
            ArmSpec::Planar(arm) => Kinematics::Planar(arm),
            ArmSpec::Urdf(urdf) => Kinematics::Spatial(Box::new(urdf.load()?)),
        })
    }

    /// Coordinates per point the page stores: a planar arm has no z.
    fn dim(&self) -> usize {
        match self {
            Kinematics::Planar(_) => 2,
            Kinematics::Spatial(_) => 3,
        }
    }

    /// The base, every joint and the hand (planar) or the joint origins and the tool point.
    fn points(&self, q: &[f64]) -> anyhow::Result<Vec<[f64; 3]>> {
        Ok(match self {
            Kinematics::Planar(arm) => redplan_core::planar::kinematics::joint_positions(arm, q)
                .into_iter()
                .map(|p| [p[0], p[1], 0.0])
                .collect(),
            Kinematics::Spatial(arm) => crate::figures::chain_points(arm, q)?,
        })
    }
}

/// The views and their scales. A planar arm: its plane, and near the hand when the seam is
/// small beside the arm. A spatial arm: top, front and side at one scale, so a metre is as long
/// in each.
fn layout(
    kinematics: &Kinematics<'_>,
    frames: &Frames,
    path: &[[f64; 3]],
    obstacles: &[Obstacle],
) -> Vec<View> {
    let arm_and_path: Vec<[f64; 3]> = frames.points.iter().flatten().chain(path).copied().collect();
    let top = HEADER + CAPTION;
    let mut views = Vec::new();
    let mut place = |caption: &str, axes: (usize, usize), window: Window, side: f64, scale: Option<f64>| {
        let left = MARGIN + views.len() as f64 * (side + GAP);
        let rect = (left, top, side, side);
        let fit = ((side - 2.0 * INSET) / window.width()).min((side - 2.0 * INSET) / window.height());
        let scale = scale.unwrap_or(fit).min(fit);
        let centre = window.centre();
        let origin = (
            left + side / 2.0 - scale * centre.0,
            top + side / 2.0 + scale * centre.1,
        );
        views.push(View {
            caption: caption.to_string(),
            axes,
            scale,
            origin,
            rect,
        });
    };
    match kinematics {
        Kinematics::Planar(_) => {
            let whole = Window::with_nearby(&arm_and_path, (0, 1), 0.06, obstacles);
            let near = Window::with_nearby(path, (0, 1), 0.25, obstacles);
            let zoom = near.width().max(near.height()) < 0.25 * whole.width().max(whole.height());
            let side = if zoom { 460.0 } else { 640.0 };
            place("the arm in its plane (x right, y up)", (0, 1), whole, side, None);
            if zoom {
                place("near the hand", (0, 1), near, side, None);
            }
        }
        Kinematics::Spatial(_) => {
            const VIEWS: [(&str, (usize, usize)); 3] = [
                ("top (x right, y up)", (0, 1)),
                ("front (x right, z up)", (0, 2)),
                ("side (y right, z up)", (1, 2)),
            ];
            let side = 400.0;
            let windows = VIEWS.map(|(_, axes)| Window::with_nearby(&arm_and_path, axes, 0.06, obstacles));
            let common = windows
                .iter()
                .map(|w| ((side - 2.0 * INSET) / w.width()).min((side - 2.0 * INSET) / w.height()))
                .fold(f64::INFINITY, f64::min);
            for ((caption, axes), window) in VIEWS.into_iter().zip(windows) {
                place(caption, axes, window, side, Some(common));
            }
        }
    }
    views
}

/// Space kept free inside a view's border (pixels).
const INSET: f64 = 10.0;

/// A rectangle of two world coordinates (m).
#[derive(Debug, Clone, Copy)]
struct Window {
    lo: (f64, f64),
    hi: (f64, f64),
}

impl Window {
    /// The bounding box of `points` in the `axes` coordinates, widened by `pad` of its larger
    /// side (and to a non-zero size).
    fn around(points: &[[f64; 3]], axes: (usize, usize), pad: f64) -> Window {
        let mut lo = (f64::INFINITY, f64::INFINITY);
        let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in points.iter().filter(|p| p.iter().all(|c| c.is_finite())) {
            lo = (lo.0.min(p[axes.0]), lo.1.min(p[axes.1]));
            hi = (hi.0.max(p[axes.0]), hi.1.max(p[axes.1]));
        }
        if !lo.0.is_finite() {
            return Window {
                lo: (-1.0, -1.0),
                hi: (1.0, 1.0),
            };
        }
        let margin = (pad * (hi.0 - lo.0).max(hi.1 - lo.1)).max(1e-6);
        Window {
            lo: (lo.0 - margin, lo.1 - margin),
            hi: (hi.0 + margin, hi.1 + margin),
        }
    }

    /// [`Window::around`] `points` and the obstacles that lie wholly near them (within half the
    /// window's size beyond it): a fixture beside the seam is shown whole, a table or a wall
    /// larger than the arm's reach is cut at the view's border.
    fn with_nearby(points: &[[f64; 3]], axes: (usize, usize), pad: f64, obstacles: &[Obstacle]) -> Window {
        let own = Window::around(points, axes, pad);
        let (dx, dy) = (own.width() / 2.0, own.height() / 2.0);
        let mut all = points.to_vec();
        for extent in obstacles.iter().filter_map(|o| o.shape.extent()) {
            let near = extent.iter().all(|p| {
                (own.lo.0 - dx..=own.hi.0 + dx).contains(&p[axes.0])
                    && (own.lo.1 - dy..=own.hi.1 + dy).contains(&p[axes.1])
            });
            if near {
                all.extend(extent);
            }
        }
        Window::around(&all, axes, pad)
    }

    fn width(&self) -> f64 {
        self.hi.0 - self.lo.0
    }

    fn height(&self) -> f64 {
        self.hi.1 - self.lo.1
    }

    fn centre(&self) -> (f64, f64) {
        ((self.lo.0 + self.hi.0) / 2.0, (self.lo.1 + self.hi.1) / 2.0)
    }
}

/// Every k-th point, the last always kept.
fn every_kth(points: &[[f64; 3]], max_points: usize) -> Vec<[f64; 3]> {
    let step = points.len().div_ceil(max_points.max(2)).max(1);
    let mut out: Vec<[f64; 3]> = points.iter().step_by(step).copied().collect();
    if let Some(last) = points.last()
        && out.last() != Some(last)
    {
        out.push(*last);
    }
    out
}

/// What the page is drawn from.
struct Page<'a> {
    plan: &'a Plan,
    obstacles: &'a [Obstacle],
    frames: &'a Frames,
    path: &'a [[f64; 3]],
    views: &'a [View],
    duration: f64,
    slowdown: f64,
    at: Option<f64>,
    dim: usize,
}

const STYLE: &str = "body{font-family:sans-serif;margin:12px;color:#222;background:#fff}\
svg text{font-family:sans-serif}\
.frame{fill:#fbfbfb;stroke:#bbb}\
.caption{font-size:14px;fill:#444}\
.path{fill:none;stroke:#a9c1e6;stroke-width:2}\
.trace{fill:none;stroke:#1f5ab4;stroke-width:3;stroke-linejoin:round}\
.arm{fill:none;stroke:#555;stroke-width:5;stroke-linecap:round;stroke-linejoin:round}\
.joint{fill:#fff;stroke:#333;stroke-width:1.5}\
.hand{fill:#e67814;stroke:#7a3c00;stroke-width:1}\
.base{fill:#222}\
.obstacles{fill:#b5651d;fill-opacity:.35;stroke:#7a3c00;stroke-width:1}\
.obstacles .capsule{stroke:#b5651d;stroke-opacity:.45;stroke-linecap:round}\
.bar{stroke:#333;stroke-width:2}.bar-label{font-size:12px;fill:#333}\
#controls{margin-top:6px;display:flex;gap:12px;align-items:center;font-size:14px}\
#scrub{width:420px}.hint{color:#777}";

fn html(page: &Page<'_>) -> String {
    let plan = page.plan;
    let t0 = page.at.unwrap_or(0.0);
    let now = page.frames.at(t0);
    let width = MARGIN * 2.0 + page.views.len() as f64 * (page.views[0].rect.2 + GAP) - GAP;
    let height = HEADER + CAPTION + page.views[0].rect.3 + LEGEND;
    let mut out = String::with_capacity(64 * 1024);
    let name = escape(&plan.scenario.name);
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
<title>redplan: {name}</title><style>{STYLE}</style></head><body>\n"
    );
    let _ = writeln!(
        out,
        "<svg id=\"animation\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" \
viewBox=\"0 0 {w} {h}\" data-t=\"{t}\" data-duration=\"{d}\" data-slowdown=\"{s}\" data-frames=\"{n}\">",
        w = fmt_px(width),
        h = fmt_px(height),
        t = fmt_time(t0),
        d = fmt_time(page.duration),
        s = fmt_num(page.slowdown),
        n = page.frames.t.len(),
    );
    let _ = write!(
        out,
        "<text x=\"{MARGIN}\" y=\"22\" font-size=\"18\" font-weight=\"bold\">{name}</text>\n\
<text x=\"{MARGIN}\" y=\"44\" font-size=\"14\" fill=\"#444\">seam speed {speed} m/s, {planner} planner; \
playback {slow}</text>\n\
<text id=\"clock\" x=\"{right}\" y=\"22\" font-size=\"18\" text-anchor=\"end\">{clock}</text>\n",
        speed = redplan_core::error::compact(plan.speed),
        planner = escape(&plan.planner),
        slow = if page.slowdown > 1.0 {
            format!("slowed down {}x", fmt_num(page.slowdown))
        } else {
            "in real time".to_string()
        },
        right = fmt_px(width - MARGIN),
        clock = clock(t0, page.duration),
    );
    out.push_str("<defs>");
    for (k, view) in page.views.iter().enumerate() {
        let _ = write!(
            out,
            "<clipPath id=\"clip{k}\"><rect {}/></clipPath>",
            rect_attributes(view.rect)
        );
    }
    out.push_str("</defs>\n");
    let hand_index = page.frames.points[0].len() - 1;
    let trace_end = page.frames.t.partition_point(|&t| t <= t0);
    for (k, view) in page.views.iter().enumerate() {
        let (x, y, ..) = view.rect;
        let _ = writeln!(
            out,
            "<text class=\"caption\" x=\"{}\" y=\"{}\">{}</text>",
            fmt_px(x),
            fmt_px(y - 6.0),
            escape(&view.caption)
        );
        let _ = writeln!(out, "<rect class=\"frame\" {}/>", rect_attributes(view.rect));
        let _ = write!(
            out,
            "<g class=\"view\" data-axes=\"{}\" data-scale=\"{}\" data-origin-x=\"{}\" data-origin-y=\"{}\" \
clip-path=\"url(#clip{k})\">",
            view.axes_name(),
            fmt_num(view.scale),
            fmt_num(view.origin.0),
            fmt_num(view.origin.1)
        );
        shapes::draw(page.obstacles, view, &mut out);
        let _ = write!(
            out,
            "<polyline class=\"path\" points=\"{}\"/>",
            points(view, page.path.iter())
        );
        let trace = page.frames.points[..trace_end]
            .iter()
            .map(|f| &f[hand_index])
            .chain(std::iter::once(&now[hand_index]));
        let _ = write!(
            out,
            "<polyline class=\"trace\" points=\"{}\"/>",
            points(view, trace)
        );
        let base = view.pixel(now[0]);
        let _ = write!(
            out,
            "<rect class=\"base\" x=\"{}\" y=\"{}\" width=\"12\" height=\"12\"/>",
            fmt_px(base.0 - 6.0),
            fmt_px(base.1 - 6.0)
        );
        let _ = write!(
            out,
            "<polyline class=\"arm\" points=\"{}\"/>",
            points(view, now.iter())
        );
        for p in &now[..hand_index] {
            let (px, py) = view.pixel(*p);
            let _ = write!(
                out,
                "<circle class=\"joint\" cx=\"{}\" cy=\"{}\" r=\"4\"/>",
                fmt_px(px),
                fmt_px(py)
            );
        }
        let (hx, hy) = view.pixel(now[hand_index]);
        let _ = write!(
            out,
            "<circle class=\"hand\" cx=\"{}\" cy=\"{}\" r=\"5\"/>",
            fmt_px(hx),
            fmt_px(hy)
        );
        out.push_str("</g>");
        scale_bar(view, &mut out);
        out.push('\n');
    }
    legend(page, height, &mut out);
    out.push_str("</svg>\n");
    let _ = writeln!(
        out,
        "<div id=\"controls\"><button id=\"play\" type=\"button\">{play}</button>\
<input id=\"scrub\" type=\"range\" min=\"0\" max=\"{d}\" step=\"any\" value=\"{t}\" aria-label=\"time\">\
<label>speed <select id=\"rate\"><option value=\"0.25\">1/4</option><option value=\"0.5\">1/2</option>\
<option value=\"1\" selected>1</option><option value=\"2\">2</option><option value=\"4\">4</option></select></label>\
<span class=\"hint\">space: play/pause; a frame: add #t=SECONDS to the address</span></div>",
        play = if page.at.is_some() { "Play" } else { "Pause" },
        d = fmt_time(page.duration),
        t = fmt_time(t0),
    );
    frames_json(page, &mut out);
    let _ = write!(
        out,
        "<script>\"use strict\";const FROZEN_AT={};\n{}</script>\n</body></html>\n",
        page.at.map_or("null".to_string(), fmt_time),
        include_str!("player.js")
    );
    out
}

/// The frames for the script: time (s) and the points' coordinates, `dim` per point, rounded to
/// a twentieth of a pixel of the finest view.
fn frames_json(page: &Page<'_>, out: &mut String) {
    let finest = page.views.iter().map(|v| v.scale).fold(0.0, f64::max);
    let decimals = ((finest * 20.0).log10().ceil().max(0.0) as usize).clamp(3, 9);
    let _ = write!(
        out,
        "<script type=\"application/json\" id=\"frames\">{{\"dim\":{},\"t\":[",
        page.dim
    );
    for (k, t) in page.frames.t.iter().enumerate() {
        let _ = write!(out, "{}{}", if k == 0 { "" } else { "," }, fmt_time(*t));
    }
    out.push_str("],\"p\":[");
    for (k, frame) in page.frames.points.iter().enumerate() {
        out.push_str(if k == 0 { "[" } else { ",[" });
        let mut first = true;
        for p in frame {
            for c in &p[..page.dim] {
                let _ = write!(out, "{}{}", if first { "" } else { "," }, fmt_fixed(*c, decimals));
                first = false;
            }
        }
        out.push(']');
    }
    out.push_str("]}</script>\n");
}

/// A bar of a round length, about a fifth of the view, in its lower left corner.
fn scale_bar(view: &View, out: &mut String) {
    let (x, y, w, h) = view.rect;
    let target = 0.2 * w / view.scale;
    let decade = 10f64.powi(target.log10().floor() as i32);
    let length = [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|l| *l <= target)
        .unwrap_or(decade);
    let label = if length >= 1.0 {
        format!("{} m", fmt_fixed(length, 6))
    } else {
        format!("{} mm", fmt_fixed(length * 1e3, 6))
    };
    let (x0, y0) = (x + 12.0, y + h - 12.0);
    let _ = write!(
        out,
        "<line class=\"bar\" x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\"/><text class=\"bar-label\" x=\"{}\" y=\"{}\">{label}</text>",
        fmt_px(x0),
        fmt_px(y0),
        fmt_px(x0 + length * view.scale),
        fmt_px(y0),
        fmt_px(x0),
        fmt_px(y0 - 6.0)
    );
}

fn legend(page: &Page<'_>, height: f64, out: &mut String) {
    let y = height - LEGEND / 2.0;
    let mut x = MARGIN;
    let mut entry = |mark: String, label: &str, out: &mut String| {
        let _ = write!(
            out,
            "<g transform=\"translate({},{})\">{mark}<text x=\"30\" y=\"5\" font-size=\"13\">{label}</text></g>",
            fmt_px(x),
            fmt_px(y)
        );
        x += 40.0 + 7.0 * label.chars().count() as f64;
    };
    out.push_str("<g class=\"legend\">");
    entry(
        "<line class=\"arm\" x1=\"2\" y1=\"0\" x2=\"24\" y2=\"0\"/>".into(),
        "arm",
        out,
    );
    entry(
        "<circle class=\"hand\" cx=\"12\" cy=\"0\" r=\"5\"/>".into(),
        "hand",
        out,
    );
    entry(
        "<line class=\"path\" x1=\"0\" y1=\"0\" x2=\"24\" y2=\"0\"/>".into(),
        "path",
        out,
    );
    entry(
        "<line class=\"trace\" x1=\"0\" y1=\"0\" x2=\"24\" y2=\"0\"/>".into(),
        "hand so far",
        out,
    );
    if !page.obstacles.is_empty() {
        entry(
            "<rect class=\"obstacles\" x=\"2\" y=\"-7\" width=\"20\" height=\"14\"/>".into(),
            "obstacles",
            out,
        );
    }
    out.push_str("</g>\n");
}

/// `points` in pixels, as an SVG `points` attribute.
fn points<'p>(view: &View, points: impl Iterator<Item = &'p [f64; 3]>) -> String {
    let mut text = String::new();
    for (k, p) in points.enumerate() {
        let (x, y) = view.pixel(*p);
        let _ = write!(
            text,
            "{}{},{}",
            if k == 0 { "" } else { " " },
            fmt_px(x),
            fmt_px(y)
        );
    }
    text
}

/// The attributes of an SVG `rect` at (left, top, width, height).
fn rect_attributes((x, y, w, h): (f64, f64, f64, f64)) -> String {
    format!(
        "x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"",
        fmt_px(x),
        fmt_px(y),
        fmt_px(w),
        fmt_px(h)
    )
}

/// The clock's text; the script writes the same.
fn clock(t: f64, duration: f64) -> String {
    if duration < 1.0 {
        format!("t = {:.2} ms of {:.2} ms", t * 1e3, duration * 1e3)
    } else {
        format!("t = {t:.3} s of {duration:.3} s")
    }
}

/// A pixel coordinate: two decimals, as the script writes them.
fn fmt_px(v: f64) -> String {
    fmt_fixed(v, 2)
}

/// A time (s) to the nanosecond.
fn fmt_time(v: f64) -> String {
    fmt_fixed(v, 9)
}

/// A number exactly (the shortest text that reads back as `v`).
fn fmt_num(v: f64) -> String {
    format!("{v}")
}

/// `v` with at most `decimals` decimals, trailing zeros dropped.
fn fmt_fixed(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        &text
    };
    if text == "-0" {
        "0".to_string()
    } else {
        text.to_string()
    }
}

/// Text safe inside an element or a quoted attribute.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slowdown_is_round_and_makes_the_playback_last() {
        assert_eq!(slowdown(10.0), 1.0);
        assert_eq!(slowdown(2.0), 2.0);
        assert_eq!(slowdown(0.028), 200.0);
        assert_eq!(slowdown(0.23), 20.0);
        assert_eq!(slowdown(0.004), 1000.0);
        assert_eq!(slowdown(0.0), 1.0);
    }

    #[test]
    fn numbers_are_short() {
        assert_eq!(fmt_fixed(1.5, 4), "1.5");
        assert_eq!(fmt_fixed(-0.00001, 2), "0");
        assert_eq!(fmt_fixed(12.0, 3), "12");
        assert_eq!(escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }

    #[test]
    fn views_take_in_the_obstacles_beside_the_arm_not_the_large_ones() {
        let arm = [[0.0; 3], [1.0, 1.0, 0.0]];
        let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let obstacle = |shape| Obstacle {
            name: String::new(),
            shape,
        };
        let fixture = obstacle(Shape::cuboid([1.3, 0.5, 0.0], [0.1; 3], identity));
        let table = obstacle(Shape::cuboid([0.0, 0.0, -1.0], [10.0, 10.0, 1.0], identity));
        let window = Window::with_nearby(&arm, (0, 1), 0.0, &[fixture, table]);
        assert!((window.hi.0 - 1.4).abs() < 1e-5, "{window:?}");
        assert!(
            (window.lo.0 - 0.0).abs() < 1e-5 && (window.hi.1 - 1.0).abs() < 1e-5,
            "{window:?}"
        );
    }

    #[test]
    fn frames_interpolate_between_their_instants() {
        let frames = Frames {
            t: vec![0.0, 1.0, 2.0],
            points: vec![vec![[0.0; 3]], vec![[1.0, 2.0, 0.0]], vec![[1.0, 4.0, 0.0]]],
        };
        assert_eq!(frames.at(0.5), vec![[0.5, 1.0, 0.0]]);
        assert_eq!(frames.at(1.5), vec![[1.0, 3.0, 0.0]]);
        assert_eq!(frames.at(2.0), vec![[1.0, 4.0, 0.0]]);
        assert_eq!(frames.at(-1.0), vec![[0.0; 3]]);
    }
}
