//! Watching a run: the scene of every frame (the car's pose, wheels, forces, the course)
//! taken from an [`Outcome`], drawn with plotters into an animated GIF (`symdyn simulate
//! --animate`), and handed as data to the HTML report's canvas (`report.rs`), which
//! draws the same views in the browser.
//!
//! A frame has three views: a top view that follows the car (body, wheels at their steer
//! angles, cones and gate lines, the path behind, tyre lateral-force arrows), a rear view
//! (the body rolled by φ about the roll centre, wheels, normal-force bars), and an
//! overview of the whole course with the car as a red dot; the text line gives time,
//! speed, steering-wheel angle and yaw rate.

use std::path::{Path, PathBuf};

use plotters::prelude::*;
use serde::Serialize;

use crate::sim::Outcome;

/// Frames per simulated second of `--animate`, unless `--fps` says otherwise.
pub const DEFAULT_FPS: f64 = 25.0;

/// The car's dimensions, from its parameters (overhangs and body width are drawn
/// values, not model parameters).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Body {
    /// CG to front axle \[m\].
    pub a: f64,
    /// CG to rear axle \[m\].
    pub b: f64,
    /// Front track \[m\].
    pub t_f: f64,
    /// Rear track \[m\].
    pub t_r: f64,
    /// CG height \[m\].
    pub h: f64,
    /// Roll-centre height \[m\].
    pub h_rc: f64,
    /// Wheel radius \[m\].
    pub r_e: f64,
    /// Static normal force of a wheel \[N\] (the scale of the bars).
    pub f_z0: f64,
}

/// One frame's state.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Pose {
    /// Time \[s\].
    pub t: f64,
    /// Position \[m\].
    pub x: f64,
    /// Position \[m\].
    pub y: f64,
    /// Yaw \[rad\].
    pub psi: f64,
    /// Road-wheel steer angle of the front wheels \[rad\].
    pub delta: f64,
    /// Roll \[rad\].
    pub phi: f64,
    /// Speed [km/h].
    pub speed: f64,
    /// Steering-wheel angle \[deg\].
    pub steer_deg: f64,
    /// Yaw rate [deg/s].
    pub yaw_rate_deg: f64,
    /// Lateral tyre forces fl, fr, rl, rr \[N\].
    pub f_y: [f64; 4],
    /// Normal forces fl, fr, rl, rr \[N\].
    pub f_z: [f64; 4],
}

/// A cone line of the course: from `x0` to `x1` at `y` \[m\].
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ConeLine {
    /// Start.
    pub x0: f64,
    /// End.
    pub x1: f64,
    /// Lateral position.
    pub y: f64,
}

/// What the animation shows, frame by frame.
#[derive(Clone, Debug, Serialize)]
pub struct Scene {
    /// The run's name.
    pub name: String,
    /// Dimensions.
    pub body: Body,
    /// One per frame, at `fps`.
    pub frames: Vec<Pose>,
    /// The whole path (every trace row) \[m\].
    pub path: Vec<(f64, f64)>,
    /// Cone lines of a lane change (empty otherwise).
    pub cones: Vec<ConeLine>,
    /// Frames per second.
    pub fps: f64,
}

impl Scene {
    /// The scene of `o` at `fps` frames per simulated second: frame k shows the trace
    /// row nearest to t0 + k/fps, up to the end of the run.
    pub fn of(o: &Outcome, fps: f64) -> Result<Scene, String> {
        if !(fps.is_finite() && fps > 0.0 && fps <= 100.0) {
            return Err(format!(
                "--fps {fps}: frames per second must be in (0, 100]"
            ));
        }
        let tr = &o.trace;
        let ix = o.ix;
        let p = &o.params;
        let n = tr.t.len();
        if n == 0 {
            return Err("the run has no trace to animate".into());
        }
        let (t0, t1) = (tr.t[0], tr.t[n - 1]);
        let count = ((t1 - t0) * fps).floor() as usize + 1;
        let m = p[ix.p_m_s] + 4.0 * p[ix.p_m_u];
        let body = Body {
            a: p[ix.p_a],
            b: p[ix.p_b],
            t_f: p[ix.p_t_f],
            t_r: p[ix.p_t_r],
            h: p[ix.p_h],
            h_rc: p[ix.p_h_rc],
            r_e: p[ix.p_r_e],
            f_z0: m * 9.81 / 4.0,
        };
        let mut frames = Vec::with_capacity(count);
        let mut i = 0;
        for k in 0..count {
            let t = t0 + k as f64 / fps;
            while i + 1 < n && (tr.t[i + 1] - t).abs() <= (tr.t[i] - t).abs() {
                i += 1;
            }
            let (x, u, y) = (&tr.x[i], &tr.u[i], &tr.y[i]);
            frames.push(Pose {
                t: tr.t[i],
                x: x[ix.x],
                y: x[ix.y],
                psi: x[ix.psi],
                delta: u[ix.delta_sw] / p[ix.p_i_s],
                phi: x[ix.phi],
                speed: x[ix.v_x] * 3.6,
                steer_deg: u[ix.delta_sw].to_degrees(),
                yaw_rate_deg: x[ix.r].to_degrees(),
                f_y: ix.f_y.map(|k| y[k]),
                f_z: ix.f_z.map(|k| y[k]),
            });
        }
        let cones = o
            .course
            .as_ref()
            .map(|c| {
                c.gates
                    .iter()
                    .flat_map(|g| {
                        [g.y_left, g.y_right].map(|y| ConeLine {
                            x0: g.x0,
                            x1: g.x1,
                            y,
                        })
                    })
                    .collect()
            })
            .unwrap_or_default();
        Ok(Scene {
            name: o.scenario.name.clone(),
            body,
            frames,
            path: (0..n).map(|i| (tr.x[i][ix.x], tr.x[i][ix.y])).collect(),
            cones,
            fps,
        })
    }

    /// The extent of the path and the cones: (x_min, x_max, y_min, y_max) \[m\].
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        let mut b = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        let pts = self
            .path
            .iter()
            .copied()
            .chain(self.cones.iter().flat_map(|c| [(c.x0, c.y), (c.x1, c.y)]));
        for (x, y) in pts.filter(|(x, y)| x.is_finite() && y.is_finite()) {
            b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
        }
        if !b.0.is_finite() {
            return (-1.0, 1.0, -1.0, 1.0);
        }
        b
    }
}

/// Pixel size of a GIF frame.
pub const SIZE: (u32, u32) = (800, 400);

const BLUE: RGBColor = RGBColor(0, 102, 204);
const GREY: RGBColor = RGBColor(153, 153, 153);
const ORANGE: RGBColor = RGBColor(255, 102, 0);
const RED: RGBColor = RGBColor(255, 0, 0);
const GREEN: RGBColor = RGBColor(0, 153, 51);
const ROAD: RGBColor = RGBColor(204, 204, 204);

/// Screen transform of a view: world (x, y) [m] to pixels, `s` px/m about a centre.
#[derive(Clone, Copy)]
struct View {
    cx: f64,
    cy: f64,
    ox: i32,
    oy: i32,
    s: f64,
}

impl View {
    fn px(&self, x: f64, y: f64) -> (i32, i32) {
        (
            self.ox + ((x - self.cx) * self.s).round() as i32,
            // Screen y grows downwards; world y (left) upwards.
            self.oy - ((y - self.cy) * self.s).round() as i32,
        )
    }
}

/// (x, y) of body-frame point (bx, by) of a car at (x, y, psi).
fn world(p: &Pose, bx: f64, by: f64) -> (f64, f64) {
    let (s, c) = p.psi.sin_cos();
    (p.x + c * bx - s * by, p.y + s * bx + c * by)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

fn e<E: std::fmt::Debug>(err: E) -> String {
    format!("cannot draw a frame: {err:?}")
}

/// Draws frame `k` of `scene` into `area` (`SIZE` pixels).
fn draw_frame(area: &Area<'_>, scene: &Scene, k: usize) -> Result<(), String> {
    let p = &scene.frames[k];
    let b = scene.body;
    area.fill(&WHITE).map_err(e)?;
    let (w, h) = (SIZE.0 as i32, SIZE.1 as i32);
    let top_w = w * 5 / 8;
    // Top view: 9 px/m, the car at the left third, looking along +x.
    let v = View {
        cx: p.x,
        cy: p.y,
        ox: top_w / 3,
        oy: h / 2,
        s: 12.0,
    };
    for c in &scene.cones {
        let (a, z) = (v.px(c.x0, c.y), v.px(c.x1, c.y));
        area.draw(&PathElement::new(vec![a, z], ORANGE.stroke_width(1)))
            .map_err(e)?;
        // A cone about every 3 m, both ends included (as the report's canvas does).
        let steps = ((c.x1 - c.x0) / 3.0).ceil().max(1.0) as usize;
        for i in 0..=steps {
            let x = c.x0 + (c.x1 - c.x0) * i as f64 / steps as f64;
            area.draw(&Circle::new(v.px(x, c.y), 3, ORANGE.filled()))
                .map_err(e)?;
        }
    }
    let i_now = scene
        .path
        .iter()
        .position(|&(x, _)| x >= p.x)
        .unwrap_or(scene.path.len());
    let behind: Vec<(i32, i32)> = scene.path[..i_now.min(scene.path.len())]
        .iter()
        .map(|&(x, y)| v.px(x, y))
        .filter(|q| q.0 > -50)
        .collect();
    if behind.len() > 1 {
        area.draw(&PathElement::new(behind, BLUE.stroke_width(1)))
            .map_err(e)?;
    }
    let (front, rear, half) = (b.a + 0.9, -(b.b + 1.0), 0.5 * b.t_f.max(b.t_r) + 0.1);
    let outline: Vec<(i32, i32)> = [(front, half), (front, -half), (rear, -half), (rear, half)]
        .iter()
        .map(|&(bx, by)| {
            let (x, y) = world(p, bx, by);
            v.px(x, y)
        })
        .collect();
    area.draw(&Polygon::new(outline.clone(), BLUE.mix(0.25)))
        .map_err(e)?;
    let mut closed = outline;
    closed.push(closed[0]);
    area.draw(&PathElement::new(closed, BLUE.stroke_width(2)))
        .map_err(e)?;
    let corners = [
        (b.a, 0.5 * b.t_f, p.delta),
        (b.a, -0.5 * b.t_f, p.delta),
        (-b.b, 0.5 * b.t_r, 0.0),
        (-b.b, -0.5 * b.t_r, 0.0),
    ];
    for (k, &(bx, by, d)) in corners.iter().enumerate() {
        let (sd, cd) = d.sin_cos();
        let (l, wd) = (b.r_e, 0.11);
        let tyre: Vec<(i32, i32)> = [(l, wd), (l, -wd), (-l, -wd), (-l, wd)]
            .iter()
            .map(|&(tx, ty)| {
                let (x, y) = world(p, bx + cd * tx - sd * ty, by + sd * tx + cd * ty);
                v.px(x, y)
            })
            .collect();
        area.draw(&Polygon::new(tyre, BLACK.filled())).map_err(e)?;
        // The lateral force along the wheel's own y axis: 1 m per 2 kN.
        let len = p.f_y[k] / 2000.0;
        let (x0, y0) = world(p, bx, by);
        let (x1, y1) = world(p, bx - sd * len, by + cd * len);
        area.draw(&PathElement::new(
            vec![v.px(x0, y0), v.px(x1, y1)],
            GREEN.stroke_width(3),
        ))
        .map_err(e)?;
    }
    // Overview: the whole course, the car a red dot.
    let (x0, x1, y0, y1) = scene.bounds();
    let (ow, oh) = (top_w - 20, 60);
    let s = ((ow as f64) / (x1 - x0).max(1.0)).min(oh as f64 / (y1 - y0).max(1.0));
    let ov = View {
        cx: 0.5 * (x0 + x1),
        cy: 0.5 * (y0 + y1),
        ox: 10 + ow / 2,
        oy: h - 10 - oh / 2,
        s,
    };
    area.draw(&Rectangle::new(
        [(8, h - 12 - oh), (12 + ow, h - 8)],
        ROAD.stroke_width(1),
    ))
    .map_err(e)?;
    let all: Vec<(i32, i32)> = scene.path.iter().map(|&(x, y)| ov.px(x, y)).collect();
    area.draw(&PathElement::new(all, GREY.stroke_width(1)))
        .map_err(e)?;
    for c in &scene.cones {
        area.draw(&PathElement::new(
            vec![ov.px(c.x0, c.y), ov.px(c.x1, c.y)],
            ORANGE.stroke_width(2),
        ))
        .map_err(e)?;
    }
    area.draw(&Circle::new(ov.px(p.x, p.y), 5, RED.filled()))
        .map_err(e)?;

    // Rear view, right: 60 px/m, ground at 80% height.
    let rx = top_w + (w - top_w) / 2;
    let ground = h * 4 / 5;
    let rs = 60.0;
    let at = |lat: f64, up: f64| {
        (
            rx - (lat * rs).round() as i32,
            ground - (up * rs).round() as i32,
        )
    };
    area.draw(&PathElement::new(
        vec![(top_w + 10, ground), (w - 10, ground)],
        BLACK.stroke_width(2),
    ))
    .map_err(e)?;
    let tw = 0.5 * b.t_f;
    for side in [1.0, -1.0] {
        let c = side * tw;
        area.draw(&Rectangle::new(
            [at(c + 0.11, 2.0 * b.r_e), at(c - 0.11, 0.0)],
            BLACK.filled(),
        ))
        .map_err(e)?;
    }
    // Body: a box from 0.25 m to 1.35 m over the ground, rolled by phi about the roll
    // centre (seen from behind, +y is left: positive roll lifts the left side).
    let (sp, cp) = p.phi.sin_cos();
    let rc = b.h_rc;
    let half = tw + 0.15;
    let boxed: Vec<(i32, i32)> = [
        (half, 0.25),
        (-half, 0.25),
        (-half * 0.85, 1.35),
        (half * 0.85, 1.35),
    ]
    .iter()
    .map(|&(l, u)| {
        let (dl, du) = (l, u - rc);
        at(cp * dl - sp * du, rc + sp * dl + cp * du)
    })
    .collect();
    area.draw(&Polygon::new(boxed.clone(), BLUE.mix(0.25)))
        .map_err(e)?;
    let mut closed = boxed;
    closed.push(closed[0]);
    area.draw(&PathElement::new(closed, BLUE.stroke_width(2)))
        .map_err(e)?;
    // Normal-force bars, fl fr rl rr, beside each other: full height = 2 × static.
    let bar_x0 = top_w + 30;
    let bar_w = (w - top_w - 60) / 4;
    for k in 0..4 {
        let frac = (p.f_z[k] / (2.0 * b.f_z0)).clamp(0.0, 1.0);
        let x = bar_x0 + k as i32 * bar_w;
        let top = 50 + ((1.0 - frac) * 80.0) as i32;
        area.draw(&Rectangle::new(
            [(x + 4, top), (x + bar_w - 4, 130)],
            GREEN.filled(),
        ))
        .map_err(e)?;
        area.draw(&Rectangle::new(
            [(x + 4, 50), (x + bar_w - 4, 130)],
            GREY.stroke_width(1),
        ))
        .map_err(e)?;
        area.draw(&Text::new(
            ["fl", "fr", "rl", "rr"][k],
            (x + bar_w / 2 - 6, 134),
            ("sans-serif", 13).into_font().color(&BLACK),
        ))
        .map_err(e)?;
    }
    area.draw(&Text::new(
        "F_z",
        (bar_x0, 34),
        ("sans-serif", 13).into_font().color(&BLACK),
    ))
    .map_err(e)?;
    let text = format!(
        "t = {:5.2} s   v = {:5.1} km/h   steering wheel {:6.1} deg   yaw rate {:5.1} deg/s",
        p.t, p.speed, p.steer_deg, p.yaw_rate_deg
    );
    area.draw(&Text::new(
        text,
        (10, 10),
        ("sans-serif", 16).into_font().color(&BLACK),
    ))
    .map_err(e)?;
    area.draw(&Text::new(
        format!("{}   roll {:5.2} deg", scene.name, p.phi.to_degrees()),
        (top_w + 10, h - 30),
        ("sans-serif", 14).into_font().color(&BLACK),
    ))
    .map_err(e)?;
    Ok(())
}

/// The GIF palette: the 6×6×6 colour cube (levels 0, 51, ..., 255), which holds every
/// colour the frames draw exactly; anti-aliased edges go to the nearest level.
fn palette() -> Vec<u8> {
    let mut p = Vec::with_capacity(256 * 3);
    for r in 0..6u8 {
        for g in 0..6u8 {
            for b in 0..6u8 {
                p.extend_from_slice(&[r * 51, g * 51, b * 51]);
            }
        }
    }
    p.resize(256 * 3, 0);
    p
}

fn index(rgb: &[u8]) -> u8 {
    let q = |c: u8| (u16::from(c) + 25) / 51;
    (q(rgb[0]) * 36 + q(rgb[1]) * 6 + q(rgb[2])) as u8
}

/// Writes the animation of `scene` to `path` (atomically); returns the frame count.
pub fn gif(scene: &Scene, path: &Path) -> Result<usize, String> {
    crate::plot::register_fonts();
    let (w, h) = SIZE;
    let mut bytes = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut bytes, w as u16, h as u16, &palette())
            .map_err(|e| format!("gif: {e}"))?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(|e| format!("gif: {e}"))?;
        let delay = (100.0 / scene.fps).round().max(1.0) as u16;
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        let mut indexed = vec![0u8; (w * h) as usize];
        for k in 0..scene.frames.len() {
            {
                let area = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
                draw_frame(&area, scene, k)?;
                area.present().map_err(e)?;
            }
            for (i, px) in rgb.chunks_exact(3).enumerate() {
                indexed[i] = index(px);
            }
            let mut frame =
                gif::Frame::from_indexed_pixels(w as u16, h as u16, indexed.clone(), None);
            frame.delay = delay;
            enc.write_frame(&frame).map_err(|e| format!("gif: {e}"))?;
        }
    }
    crate::output::write_atomic(path, &bytes)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(scene.frames.len())
}

/// `symdyn simulate --animate`: `DIR/<name>.gif` of `o` at `fps`.
pub fn animate(o: &Outcome, dir: &Path, fps: f64) -> Result<PathBuf, String> {
    let scene = Scene::of(o, fps)?;
    let path = dir.join(format!("{}.gif", o.scenario.name));
    gif(&scene, &path)?;
    Ok(path)
}
