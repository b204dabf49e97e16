//! `symdyn bump`: the quarter car over a half-cosine bump, with RK4 (the smallest job that
//! runs generated code end to end).

use std::path::{Path, PathBuf};
use std::time::Instant;

use symdyn_models::quarter_car as qc;
use symdyn_runtime::{simulate, ModelSystem, Output, Rk4};

use crate::output::{header, SeriesWriter};

/// A half-cosine bump: `h/2 (1 - cos(2 pi s / L))` for `0 <= s <= L`, else 0.
#[derive(Clone, Copy, Debug)]
pub struct Bump {
    /// Height \[m\].
    pub height: f64,
    /// Length along the road \[m\].
    pub length: f64,
    /// Vehicle speed [m/s].
    pub speed: f64,
    /// Time the tyre reaches the bump \[s\].
    pub t_start: f64,
}

impl Default for Bump {
    fn default() -> Self {
        Bump {
            height: 0.05,
            length: 1.0,
            speed: 20.0 / 3.6,
            t_start: 0.5,
        }
    }
}

impl Bump {
    /// Road height under the tyre at time `t`.
    pub fn road(&self, t: f64) -> f64 {
        let s = self.speed * (t - self.t_start);
        if (0.0..=self.length).contains(&s) {
            0.5 * self.height * (1.0 - (2.0 * std::f64::consts::PI * s / self.length).cos())
        } else {
            0.0
        }
    }
}

/// Settings of the bump job.
#[derive(Clone, Debug)]
pub struct BumpJob {
    /// The bump.
    pub bump: Bump,
    /// Parameters of the quarter car.
    pub params: qc::Params,
    /// Step size \[s\].
    pub dt: f64,
    /// End time \[s\].
    pub t_end: f64,
    /// CSV file to write.
    pub out: PathBuf,
}

impl Default for BumpJob {
    fn default() -> Self {
        BumpJob {
            bump: Bump::default(),
            params: qc::Params::default(),
            dt: 1e-3,
            t_end: 3.0,
            out: PathBuf::from("out/quarter_car.csv"),
        }
    }
}

/// What the job found.
#[derive(Clone, Debug)]
pub struct BumpSummary {
    /// Peak body displacement \[m\] and its time \[s\].
    pub peak_z_s: (f64, f64),
    /// Peak absolute body acceleration [m/s^2].
    pub peak_a_s: f64,
    /// Smallest tyre normal force \[N\] (0 means the tyre left the road).
    pub min_f_z: f64,
    /// Largest suspension compression and extension \[m\].
    pub susp_travel: (f64, f64),
    /// Final state.
    pub x_end: [f64; qc::N_STATES],
    /// Steps taken.
    pub steps: u64,
    /// Rows written.
    pub rows: usize,
    /// Wall time of the integration and output \[s\].
    pub wall: f64,
    /// The CSV written.
    pub out: PathBuf,
}

impl BumpJob {
    /// Runs the job, writing the CSV.
    pub fn run(&self) -> Result<BumpSummary, String> {
        let bump = self.bump;
        let mut columns = vec![header("t", "s")];
        columns.extend(
            qc::STATE_NAMES
                .iter()
                .zip(qc::STATE_UNITS)
                .map(|(n, u)| header(n, u)),
        );
        columns.extend(
            qc::INPUT_NAMES
                .iter()
                .zip(qc::INPUT_UNITS)
                .map(|(n, u)| header(n, u)),
        );
        columns.extend(
            qc::OUTPUT_NAMES
                .iter()
                .zip(qc::OUTPUT_UNITS)
                .map(|(n, u)| header(n, u)),
        );
        let mut w = SeriesWriter::create(&self.out, &columns)
            .map_err(|e| format!("cannot write {}: {e}", self.out.display()))?;
        let mut sys =
            ModelSystem::new(qc::rhs, self.params, move |t, _x: &[f64; 4]| [bump.road(t)])
                .with_names(&qc::STATE_NAMES);
        let mut x = qc::X0;
        let mut s = BumpSummary {
            peak_z_s: (0.0, 0.0),
            peak_a_s: 0.0,
            min_f_z: f64::INFINITY,
            susp_travel: (0.0, 0.0),
            x_end: x,
            steps: 0,
            rows: 0,
            wall: 0.0,
            out: self.out.clone(),
        };
        let p = self.params;
        let mut io_err = None;
        let mut row = Vec::with_capacity(columns.len());
        let start = Instant::now();
        let stats = simulate(
            &mut Rk4::with_step(self.dt),
            &mut sys,
            0.0,
            &mut x,
            self.t_end,
            Output::EveryStep,
            &[],
            u64::MAX,
            |t, x| {
                let u = [bump.road(t)];
                let mut y = [0.0; qc::N_OUTPUTS];
                qc::outputs(t, x, &u, &p, &mut y);
                if x[0].abs() > s.peak_z_s.0.abs() {
                    s.peak_z_s = (x[0], t);
                }
                s.peak_a_s = s.peak_a_s.max(y[0].abs());
                s.min_f_z = s.min_f_z.min(y[1]);
                s.susp_travel = (s.susp_travel.0.max(y[2]), s.susp_travel.1.min(y[2]));
                row.clear();
                row.push(t);
                row.extend_from_slice(x);
                row.extend_from_slice(&u);
                row.extend_from_slice(&y);
                if io_err.is_none() {
                    io_err = w.row(&row).err();
                }
                s.rows += 1;
            },
        )
        .map_err(|e| e.to_string())?;
        if let Some(e) = io_err {
            return Err(format!("cannot write {}: {e}", self.out.display()));
        }
        w.finish()
            .map_err(|e| format!("cannot write {}: {e}", self.out.display()))?;
        s.wall = start.elapsed().as_secs_f64();
        s.steps = stats.steps;
        s.x_end = x;
        Ok(s)
    }
}

impl BumpSummary {
    /// A short human-readable summary.
    pub fn report(&self, job: &BumpJob) -> String {
        let b = &job.bump;
        let rtf = job.t_end / self.wall.max(1e-12);
        format!(
            "quarter car over a {:.0} mm x {:.1} m half-cosine bump at {:.1} km/h (RK4, dt = {} s, {} s)\n\
             peak body displacement  {:>9.2} mm at t = {:.3} s\n\
             peak body acceleration  {:>9.3} m/s^2\n\
             suspension travel       {:>9.2} mm compression, {:.2} mm extension\n\
             minimum tyre load       {:>9.1} N{}\n\
             final body displacement {:>9.2e} m\n\
             steps {}, wall time {:.2} ms, real-time factor {:.0}x\n\
             wrote {} ({} rows)",
            b.height * 1e3,
            b.length,
            b.speed * 3.6,
            job.dt,
            job.t_end,
            self.peak_z_s.0 * 1e3,
            self.peak_z_s.1,
            self.peak_a_s,
            self.susp_travel.0 * 1e3,
            -self.susp_travel.1 * 1e3,
            self.min_f_z,
            if self.min_f_z <= 0.0 { " (tyre left the road)" } else { "" },
            self.x_end[0],
            self.steps,
            self.wall * 1e3,
            rtf,
            display(&self.out),
            self.rows,
        )
    }
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
