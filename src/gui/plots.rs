//! Live plots of the run: tracking errors, the belief against the truth (with an estimator),
//! disturbances true against estimated, control inputs, rotor speeds and sliding surfaces, on a shared
//! time axis. Behind each line, when the preview has a robustness band, the band's envelope of the same
//! series: at each sample time the lowest and highest value over its members (the nominal one included).

use eframe::egui;
use egui_plot::{AxisHints, Corner, FilledArea, Legend, Line, Plot, PlotPoints, VLine, uniform_grid_spacer};

use crate::analysis::band::Band;
use crate::metrics::step_response::on_axis;
use crate::sim::signals::*;
use crate::sim::{StepRecord, Trace};
use crate::world::signal::SignalAxis;

/// One line: a name, a colour and a value per record.
struct Series<'a> {
    name: String,
    color: egui::Color32,
    value: Box<dyn Fn(&StepRecord) -> f64 + 'a>,
}

fn rgb([r, g, b]: [u8; 3]) -> egui::Color32 {
    egui::Color32::from_rgb(r, g, b)
}

/// Every component of `signal`, named and coloured as the table has it, in the unit a person reads
/// (angles in degrees).
fn signal(signal: &'static Signal) -> Vec<Series<'static>> {
    scaled(signal, 1.0, "", 0)
}

/// Every component of `signal` times `scale`, its name followed by `suffix` (ω1/100), for a vehicle with
/// `rotors` rotors (a per-rotor signal has that many).
fn scaled(signal: &'static Signal, scale: f64, suffix: &str, rotors: usize) -> Vec<Series<'static>> {
    (0..signal.len(rotors))
        .map(|i| Series {
            name: format!("{}{suffix}", signal.label(i)),
            color: rgb(signal.colors[i]),
            value: Box::new(move |r| scale * signal.shown_component(r, i)),
        })
        .collect()
}

/// The lines of several signals, in order.
fn join<'a, const N: usize>(groups: [Vec<Series<'a>>; N]) -> Vec<Series<'a>> {
    groups.into_iter().flatten().collect()
}

/// A line that is no signal of the table (a test signal's setpoint and response).
fn series<'a>(name: &str, color: [u8; 3], value: impl Fn(&StepRecord) -> f64 + 'a) -> Series<'a> {
    Series { name: name.to_string(), color: rgb(color), value: Box::new(value) }
}

/// At most this many points per line: more than a plot's width in pixels, and it keeps the UI's cost flat
/// however long the run.
const MAX_POINTS: usize = 1200;

/// At most this many points per envelope: about a plot's width in pixels (each bucket is peak-detected,
/// so fewer points lose no excursion).
const MAX_BAND_POINTS: usize = 300;

/// A band's envelope of one series: times, lowest and highest values.
pub type Envelope = (Vec<f64>, Vec<f64>, Vec<f64>);

/// The band's envelope of one series, peak-detected: the trace is cut into at most [`MAX_BAND_POINTS`]
/// buckets, and each bucket's low and high are over every sample in it of every member that reached it
/// (so an oscillation faster than the buckets widens the band rather than aliasing; a diverged member
/// drops out where its trace ends). Each bucket spans its first to its last sample time (a stepped
/// envelope: no sample lies outside it, and it neither leads nor lags the data).
pub fn envelope(band: &Band, value: &dyn Fn(&StepRecord) -> f64) -> Envelope {
    let longest = band.members.iter().map(|m| m.trace.records.len()).max().unwrap_or(0);
    let stride = longest.div_ceil(MAX_BAND_POINTS).max(1);
    let (mut t, mut low, mut high) = (Vec::new(), Vec::new(), Vec::new());
    for start in (0..longest).step_by(stride) {
        let mut range: Option<(f64, f64, f64, f64)> = None;
        for m in &band.members {
            let end = (start + stride).min(m.trace.records.len());
            for r in m.trace.records.get(start..end).unwrap_or_default() {
                let v = value(r);
                if v.is_finite() {
                    let (t0, t1, lo, hi) = range.unwrap_or((r.t, r.t, v, v));
                    range = Some((t0.min(r.t), t1.max(r.t), lo.min(v), hi.max(v)));
                }
            }
        }
        if let Some((t0, t1, lo, hi)) = range {
            t.extend([t0, t1]);
            low.extend([lo, lo]);
            high.extend([hi, hi]);
        }
    }
    (t, low, high)
}

/// The envelopes of the band on show, computed once per band and series rather than every frame.
#[derive(Default)]
pub struct Envelopes {
    generation: Option<u64>,
    cache: std::collections::HashMap<(&'static str, usize), Envelope>,
}

impl Envelopes {
    fn get(&mut self, generation: u64, key: (&'static str, usize), make: impl FnOnce() -> Envelope) -> &Envelope {
        if self.generation != Some(generation) {
            self.cache.clear();
            self.generation = Some(generation);
        }
        self.cache.entry(key).or_insert_with(make)
    }
}

/// A pinned run drawn over the plots: its series in its own colour.
pub struct Overlay<'a> {
    pub name: &'a str,
    pub color: egui::Color32,
    pub records: &'a [StepRecord],
}

/// At most this many points per pinned run's line.
const MAX_OVERLAY_POINTS: usize = 400;

/// What the plots draw besides the run's history: the band of the preview (its generation names it).
pub struct BandView<'a> {
    pub band: &'a Band,
    pub generation: u64,
    pub envelopes: &'a mut Envelopes,
}

fn plot(
    ui: &mut egui::Ui,
    id: &'static str,
    title: &str,
    (records, band, overlays): (&[StepRecord], &mut Option<BandView>, &[Overlay]),
    cursor: Option<f64>,
    lines: Vec<Series>,
) {
    let stride = records.len().div_ceil(MAX_POINTS).max(1);
    // One line, however narrow the column: the whole title on hover.
    ui.add(egui::Label::new(egui::RichText::new(title).small().strong()).truncate());
    let link = egui::Id::unique("quadsim-time-axis");
    let mut plot = Plot::new(id)
        .height(130.0)
        // Time in seconds, with labels on every plot however narrow (see `time_step`).
        .custom_x_axes(vec![AxisHints::new_x().label_spacing(28.0..=40.0).formatter(|mark, _| seconds(mark.value))])
        .x_grid_spacer(uniform_grid_spacer(|input| {
            let major = time_step(input.bounds.1 - input.bounds.0);
            [major / 5.0, major, 5.0 * major]
        }));
    if legends_shown(ui) {
        // Translucent, and hidden with the plots' *Legends* box. Axis order (φ, θ, ψ), not alphabetical order,
        // which would put θ first.
        plot = plot.legend(
            Legend::default()
                .position(Corner::LeftTop)
                .background_alpha(0.25)
                .text_style(egui::TextStyle::Small)
                .follow_insertion_order(true),
        );
    }
    plot.link_axis(link, [true, false]).link_cursor(link, [true, false]).show(ui, |p| {
        if let Some(view) = band {
            for (i, s) in lines.iter().enumerate() {
                let (t, low, high) = view.envelopes.get(view.generation, (id, i), || envelope(view.band, &*s.value));
                let fill = s.color.gamma_multiply(0.22);
                // Unnamed: the legend lists the lines, not their envelopes.
                p.add(FilledArea::new("", t, low, high).fill_color(fill));
            }
        }
        for o in overlays {
            let stride = o.records.len().div_ceil(MAX_OVERLAY_POINTS).max(1);
            for s in &lines {
                let points: PlotPoints = o.records.iter().step_by(stride).map(|r| [r.t, (s.value)(r)]).collect();
                // Named like the pinned run: the legend shows one entry per run, in its colour.
                p.line(Line::new(o.name, points).color(o.color.gamma_multiply(0.7)).width(1.0));
            }
        }
        for s in &lines {
            let points: PlotPoints = records.iter().step_by(stride).map(|r| [r.t, (s.value)(r)]).collect();
            p.line(Line::new(s.name.as_str(), points).color(s.color).width(1.2));
        }
        if let Some(t) = cursor {
            p.vline(VLine::new("", t).color(egui::Color32::GRAY));
        }
    });
}

/// The labelled step of a time axis spanning `span` seconds: the smallest 1, 2 or 5 × 10ⁿ s that puts at
/// most four labels on it, so that a plot a few hundred points wide still reads 0, 20, 40 s (the default
/// powers of ten gave a 150-point plot of a 60 s run one label, "0").
pub fn time_step(span: f64) -> f64 {
    if !(span > 0.0 && span.is_finite()) {
        return 1.0;
    }
    let rough = span / 3.0;
    let decade = 10f64.powf(rough.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|step| *step >= rough * (1.0 - 1e-12))
        .unwrap_or(10.0 * decade)
}

/// A time tick: "20 s", "0.5 s".
fn seconds(t: f64) -> String {
    let text = format!("{t:.3}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    format!("{} s", if text == "-0" { "0" } else { text })
}

/// Whether the plots show their legends (the *Legends* box above them; on unless unticked).
fn legends_shown(ui: &egui::Ui) -> bool {
    ui.ctx().data_mut(|d| d.get_persisted::<bool>(egui::Id::unique(LEGENDS))).unwrap_or(true)
}

const LEGENDS: &str = "quadsim-plot-legends";

/// Draws the plot grid for the history of a run; `cursor` marks the scrubbed time. With a test signal on
/// `test`, its setpoint against the response leads the first column.
pub fn show(
    ui: &mut egui::Ui,
    history: &Trace,
    (mut band, overlays): (Option<BandView>, &[Overlay]),
    cursor: Option<f64>,
    test: Option<SignalAxis>,
) {
    let records = &history.records[..];
    let mut legends = legends_shown(ui);
    if ui
        .checkbox(&mut legends, "Legends")
        .on_hover_text("the plots' legends (a legend entry clicked hides its line)")
        .changed()
    {
        ui.ctx().data_mut(|d| d.insert_persisted(egui::Id::unique(LEGENDS), legends));
    }
    let deg = 180.0 / std::f64::consts::PI;
    let title = |what: &str, s: &Signal| format!("{what} ({})", s.shown_unit());
    ui.columns(3, |cols| {
        if let Some(axis) = test {
            let scale = if axis.is_attitude() { deg } else { 1.0 };
            plot(
                &mut cols[0],
                "test",
                &format!("Test signal on {}: setpoint and response ({})", axis.name(), axis.unit()),
                (records, &mut band, overlays),
                cursor,
                vec![
                    series("setpoint", [150, 180, 245], move |r| on_axis(axis, r).0 * scale),
                    series("response", [230, 70, 60], move |r| on_axis(axis, r).1 * scale),
                ],
            );
        }
        plot(
            &mut cols[0],
            "pos_err",
            &title("Position error", &POSITION_ERROR),
            (records, &mut band, overlays),
            cursor,
            signal(&POSITION_ERROR),
        );
        plot(
            &mut cols[0],
            "att_err",
            &title("Attitude error", &ATTITUDE_ERROR),
            (records, &mut band, overlays),
            cursor,
            signal(&ATTITUDE_ERROR),
        );
        if records.iter().any(|r| r.belief.is_some()) {
            let lines = join([scaled(&BELIEF_ERROR_POSITION, 1e3, "", 0), signal(&BELIEF_ERROR_ATTITUDE)]);
            let belief = "Belief − truth: position (mm), attitude (deg)";
            plot(&mut cols[0], "belief_err", belief, (records, &mut band, overlays), cursor, lines);
        }
        let lines = join([signal(&FORCE_TRUE), signal(&FORCE_ESTIMATED)]);
        plot(
            &mut cols[1],
            "force",
            "Force disturbance: true and estimated (N)",
            (records, &mut band, overlays),
            cursor,
            lines,
        );
        plot(
            &mut cols[1],
            "torque",
            &title("Torques", &TORQUE),
            (records, &mut band, overlays),
            cursor,
            signal(&TORQUE),
        );
        let count = records.first().map_or(4, |r| r.rotor_count);
        let lines = join([signal(&THRUST), scaled(&ROTOR_SPEED, 0.01, "/100", count)]);
        let rotors = "Thrust u1 (N) and rotor speeds / 100 (rad/s)";
        plot(&mut cols[2], "rotors", rotors, (records, &mut band, overlays), cursor, lines);
        let surfaces = &SLIDING_SURFACES;
        plot(
            &mut cols[2],
            "surfaces",
            &title("Sliding surfaces", surfaces),
            (records, &mut band, overlays),
            cursor,
            signal(surfaces),
        );
    });
}
