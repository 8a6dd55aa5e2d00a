//! PNG plots of the design: Bode plots (Figs. 12, 13), loop gains with their crossings,
//! the roll-life margins, the eccentricity band and the friction fit (Fig. 10).
//!
//! Text uses the DejaVu Sans TTF (Debian package fonts-dejavu-core) through plotters'
//! pure-Rust ab_glyph renderer. plotters keeps registered fonts in its own registry; the
//! font is read and registered once per process (write-once, never changed afterwards).

use super::analysis::Design;
use super::friction::FrictionId;
use super::tf::FreqResponse;
use crate::error::DesignError;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/local/share/fonts/DejaVuSans.ttf",
];

static FONT: OnceLock<Result<(), DesignError>> = OnceLock::new();

fn ensure_font() -> Result<(), DesignError> {
    FONT.get_or_init(|| {
        let mut paths: Vec<PathBuf> = Vec::new();
        if let Ok(p) = std::env::var("WEBTENSION_FONT") {
            paths.push(PathBuf::from(p));
        }
        paths.extend(FONT_CANDIDATES.iter().map(PathBuf::from));
        for p in &paths {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                    .map_err(|_| DesignError::Font(format!("{} is not a usable TTF font", p.display())));
            }
        }
        Err(DesignError::Font(format!(
            "no DejaVuSans.ttf found (install the Debian package fonts-dejavu-core or set \
             WEBTENSION_FONT); looked in {}",
            paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
        )))
    })
    .clone()
}

fn e<E: std::fmt::Debug>(title: &str) -> impl Fn(E) -> DesignError + '_ {
    move |err| DesignError::Plot { title: title.into(), reason: format!("{err:?}") }
}

const COLORS: [RGBColor; 4] =
    [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(148, 103, 189)];

/// One curve of a Bode plot.
pub struct Curve<'a> {
    pub label: String,
    pub resp: &'a FreqResponse,
}

/// Bode plot (magnitude in dB over phase in degrees) of one or more responses, with optional
/// vertical markers (rad/s, label).
pub fn bode_png(path: &Path, title: &str, curves: &[Curve], markers: &[(f64, String)]) -> Result<(), DesignError> {
    ensure_font()?;
    let root = BitMapBackend::new(path, (1000, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(e(title))?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(e(title))?;
    let (upper, lower) = root.split_vertically(390);
    let w0 = curves.iter().map(|c| c.resp.omega[0]).fold(f64::INFINITY, f64::min);
    let w1 = curves.iter().map(|c| *c.resp.omega.last().unwrap_or(&1.0)).fold(0.0, f64::max);
    let finite = |v: &[f64]| v.iter().copied().filter(|x| x.is_finite()).collect::<Vec<_>>();
    let mags: Vec<f64> = curves.iter().flat_map(|c| finite(&c.resp.mag_db)).collect();
    let phs: Vec<f64> = curves.iter().flat_map(|c| finite(&c.resp.phase_deg)).collect();
    let (mlo, mhi) = range(&mags, 10.0);
    let (plo, phi) = range(&phs, 45.0);

    let mut ch = ChartBuilder::on(&upper)
        .margin(12)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d((w0..w1).log_scale(), mlo..mhi)
        .map_err(e(title))?;
    ch.configure_mesh().y_desc("magnitude [dB]").label_style(("sans-serif", 14)).draw().map_err(e(title))?;
    ch.draw_series(LineSeries::new(vec![(w0, 0.0), (w1, 0.0)], BLACK.mix(0.4))).map_err(e(title))?;
    for (k, c) in curves.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        ch.draw_series(LineSeries::new(
            c.resp.omega.iter().zip(&c.resp.mag_db).filter(|(_, m)| m.is_finite()).map(|(w, m)| (*w, *m)),
            col.stroke_width(2),
        ))
        .map_err(e(title))?
        .label(c.label.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
    }
    for (w, _) in markers {
        ch.draw_series(LineSeries::new(vec![(*w, mlo), (*w, mhi)], BLACK.mix(0.5))).map_err(e(title))?;
    }
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e(title))?;

    let mut ch = ChartBuilder::on(&lower)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((w0..w1).log_scale(), plo..phi)
        .map_err(e(title))?;
    ch.configure_mesh()
        .x_desc("frequency ω [rad/s]")
        .y_desc("phase [deg]")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e(title))?;
    for (k, c) in curves.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        ch.draw_series(LineSeries::new(
            c.resp.omega.iter().zip(&c.resp.phase_deg).map(|(w, p)| (*w, *p)),
            col.stroke_width(2),
        ))
        .map_err(e(title))?;
    }
    if plo <= -180.0 && phi >= -180.0 {
        ch.draw_series(LineSeries::new(vec![(w0, -180.0), (w1, -180.0)], BLACK.mix(0.4))).map_err(e(title))?;
    }
    for (k, (w, label)) in markers.iter().enumerate() {
        ch.draw_series(LineSeries::new(vec![(*w, plo), (*w, phi)], BLACK.mix(0.5))).map_err(e(title))?;
        ch.draw_series(std::iter::once(Text::new(
            label.clone(),
            (*w * 1.05, phi - (0.08 + 0.07 * k as f64) * (phi - plo)),
            ("sans-serif", 13),
        )))
        .map_err(e(title))?;
    }
    root.present().map_err(e(title))?;
    Ok(())
}

fn range(v: &[f64], step: f64) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let lo = (lo / step).floor() * step - step * 0.5;
    let hi = (hi / step).ceil() * step + step * 0.5;
    (lo, hi)
}

/// Simple x-y line chart (several series sharing the axes).
pub fn xy_png(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[(String, Vec<(f64, f64)>)],
    points_only: &[bool],
) -> Result<(), DesignError> {
    ensure_font()?;
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(e(title))?;
    let xs: Vec<f64> = series.iter().flat_map(|s| s.1.iter().map(|p| p.0)).filter(|x| x.is_finite()).collect();
    let ys: Vec<f64> = series.iter().flat_map(|s| s.1.iter().map(|p| p.1)).filter(|x| x.is_finite()).collect();
    let (x0, x1) =
        (xs.iter().copied().fold(f64::INFINITY, f64::min), xs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    let (y0, y1) =
        (ys.iter().copied().fold(f64::INFINITY, f64::min), ys.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) {
        return Err(DesignError::Plot { title: title.into(), reason: "no finite data".into() });
    }
    let px = 0.05 * (x1 - x0).max(1e-12);
    let py = 0.08 * (y1 - y0).max(1e-12 * y1.abs().max(1e-12));
    let mut ch = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))
        .map_err(e(title))?;
    ch.configure_mesh().x_desc(x_desc).y_desc(y_desc).label_style(("sans-serif", 14)).draw().map_err(e(title))?;
    for (k, (label, pts)) in series.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        if points_only.get(k).copied().unwrap_or(false) {
            ch.draw_series(pts.iter().map(|p| Circle::new(*p, 5, col.filled())))
                .map_err(e(title))?
                .label(label.clone())
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, col.filled()));
        } else {
            ch.draw_series(LineSeries::new(pts.iter().copied(), col.stroke_width(2)))
                .map_err(e(title))?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
        }
    }
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e(title))?;
    root.present().map_err(e(title))?;
    Ok(())
}

/// Write every plot of the design into `dir`; returns the files written.
pub fn write_all(dir: &Path, d: &Design, friction: Option<&FrictionId>) -> Result<Vec<PathBuf>, DesignError> {
    std::fs::create_dir_all(dir).map_err(DesignError::io("create", dir))?;
    let mut out = Vec::new();
    let m = &d.mimo;

    let p = dir.join("bode_tension.png");
    bode_png(
        &p,
        "Fig. 12: T(jω)/T_ref(jω), closed MIMO loop (26)",
        &[Curve { label: "T/T_ref".into(), resp: &m.t_over_tref.response }],
        &[(m.resonance_omega, format!("resonance {:.0} rad/s", m.resonance_omega))],
    )?;
    out.push(p);

    let p = dir.join("bode_speed.png");
    bode_png(
        &p,
        "Fig. 13: ω_r(jω)/ω_r,ref(jω), closed MIMO loop (26)",
        &[Curve { label: "ω_r/ω_r,ref".into(), resp: &m.wr_over_wref.response }],
        &[],
    )?;
    out.push(p);

    for (name, l, file) in [("tension", &d.tension, "loop_tension.png"), ("speed", &d.speed, "loop_speed.png")] {
        let p = dir.join(file);
        let mk: Vec<(f64, String)> =
            l.margins.gain_crossings.iter().map(|c| (c.omega, format!("{:.1}", c.omega))).collect();
        bode_png(
            &p,
            &format!(
                "{name} loop: plant G and loop gain L = C G (PM {:.1}° at {:.1} rad/s; 0 dB crossings marked)",
                l.margins.pm_deg, l.margins.w_gc
            ),
            &[
                Curve { label: format!("L_{name} = C G"), resp: &l.loop_gain.response },
                Curve { label: format!("G_{name}"), resp: &l.plant.response },
            ],
            &mk,
        )?;
        out.push(p);
    }

    let p = dir.join("roll_life_margins.png");
    xy_png(
        &p,
        "Phase margins across the roll's life (gains fixed)",
        "unwind radius R_u [mm]",
        "phase margin [deg]",
        &[
            ("tension loop".into(), d.life.iter().map(|l| (l.R_u * 1e3, l.tension_pm_deg)).collect()),
            ("speed loop".into(), d.life.iter().map(|l| (l.R_u * 1e3, l.speed_pm_deg)).collect()),
        ],
        &[false, false],
    )?;
    out.push(p);

    let p = dir.join("eccentricity.png");
    let ec = &d.eccentricity;
    xy_png(
        &p,
        &format!(
            "Eccentricity band (unwind speed over the start-up) vs closed-loop resonance {:.0} rad/s",
            ec.resonance_omega
        ),
        "time [s]",
        "frequency [rad/s]",
        &[
            ("ω_u (disturbance frequency)".into(), ec.startup.clone()),
            (
                "closed-loop resonance".into(),
                vec![(0.0, ec.resonance_omega), (d.config.startup.t_end, ec.resonance_omega)],
            ),
        ],
        &[false, false],
    )?;
    out.push(p);

    if let Some(f) = friction {
        let p = dir.join("friction_fit.png");
        let pts: Vec<(f64, f64)> = f.samples.iter().filter(|s| !s.stuck).map(|s| (s.omega, s.torque)).collect();
        let wmax = pts.iter().map(|p| p.0).fold(0.0, f64::max);
        xy_png(
            &p,
            &format!("Fig. 10: torque vs steady speed, fit b = {:.4e} N m s/rad, C = {:.4e} N m", f.b, f.C),
            "steady speed ω_u [rad/s]",
            "drive torque K_u |u_u| [N m]",
            &[("steady states".into(), pts), ("fit C + b ω".into(), vec![(0.0, f.C), (wmax, f.C + f.b * wmax)])],
            &[true, false],
        )?;
        out.push(p);
    }
    Ok(out)
}
