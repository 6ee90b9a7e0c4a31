//! The workbench without a window: undo and redo as steps, pin numbering that never reuses a name,
//! restoring a pinned run, the session's round trip and the reset to the scenario as opened.

use quadsim::Scenario;
use quadsim::analysis::band::{BandSpec, predict};
use quadsim::gui::session::Session;
use quadsim::gui::workbench::Workbench;
use quadsim::gui::{Pinned, Preview};

fn short(k_s: f64) -> Scenario {
    let settings = [format!("controller.position.k_s=[{k_s}, {k_s}, {k_s}]"), "sim.duration=0.2".into()];
    let settings: Vec<_> = settings.iter().map(|s| s.parse().unwrap()).collect();
    Scenario::paper().with_settings(&settings).unwrap()
}

fn preview(s: &Scenario) -> Preview {
    Preview::of(s.clone(), predict(s, &|| false).unwrap(), BandSpec { members: 0, ..BandSpec::default() })
}

#[test]
fn undo_and_redo_step_through_the_changes_and_only_real_changes_are_steps() {
    let origin = short(0.5);
    let mut bench = Workbench::new(origin.clone(), None);
    assert!(!bench.can_undo() && !bench.can_redo());
    assert!(!bench.replace(origin.clone()), "the same settings are no step");
    assert!(!bench.can_undo());
    assert!(bench.replace(short(1.0)));
    assert!(bench.replace(short(2.0)));
    let what = bench.undo().expect("a step to undo");
    assert!(what.contains("k_s"), "{what}");
    assert_eq!(bench.settings, short(1.0));
    let again = bench.redo().expect("a step to redo");
    assert!(again.contains("k_s"), "{again}");
    assert_eq!(bench.settings, short(2.0));
    assert!(bench.redo().is_none(), "nothing left to redo");
    // A new change clears what could be redone.
    bench.undo();
    assert!(bench.replace(short(3.0)));
    assert!(!bench.can_redo());
    assert!(bench.reset_to_origin());
    assert_eq!(bench.settings, origin);
    assert!(!bench.reset_to_origin(), "already the origin");
    bench.undo();
    assert_eq!(bench.settings, short(3.0), "the reset was one undo step");
}

#[test]
fn pins_keep_their_names_and_a_new_pin_never_reuses_one() {
    let mut bench = Workbench::new(short(0.5), None);
    let (a, b) = (short(1.0), short(2.0));
    assert_eq!(bench.pin(preview(&a)), "P1");
    assert_eq!(bench.pin(preview(&b)), "P2");
    let removed = bench.unpin(0).expect("P1 is pinned");
    assert_eq!(removed.name, "P1");
    assert!(bench.unpin(5).is_none());
    assert_eq!(bench.pin(preview(&a)), "P3", "P1's number is not given again");
    let names: Vec<&str> = bench.pinned.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["P2", "P3"]);
    assert_ne!(bench.pinned[0].color, bench.pinned[1].color);
    // Restoring a pinned run makes its settings the current ones, as one undo step.
    assert_eq!(bench.restore_pinned(0).as_deref(), Some("P2"));
    assert_eq!(bench.settings, b);
    bench.undo();
    assert_eq!(bench.settings, short(0.5));
    assert!(bench.restore_pinned(9).is_none());
}

#[test]
fn a_session_round_trips_and_numbering_goes_on_from_its_highest_pin() {
    let path = std::path::PathBuf::from("scenarios/paper_spiral.toml");
    let mut bench = Workbench::new(short(0.5), Some(path.clone()));
    bench.pin(preview(&short(1.0)));
    bench.pin(preview(&short(2.0)));
    bench.unpin(0);
    bench.replace(short(4.0));
    let text = bench.session().to_toml();
    let session = Session::parse(&text, "test").unwrap();
    assert_eq!(session, bench.session(), "the session reads back as written");

    let mut other = Workbench::new(Scenario::paper(), None);
    let pinned: Vec<Pinned> = session
        .pinned
        .iter()
        .map(|p| Pinned { name: p.name.clone(), color: p.color, preview: preview(&p.settings) })
        .collect();
    other.restore(session, pinned);
    assert_eq!(other.settings, short(4.0));
    assert_eq!(other.origin, short(0.5));
    assert_eq!(other.scenario_path, Some(path));
    assert_eq!(other.pinned.iter().map(|p| p.name.as_str()).collect::<Vec<_>>(), ["P2"]);
    assert_eq!(other.pin(preview(&short(3.0))), "P3", "numbering goes on from the session's P2");
    other.undo();
    assert_eq!(other.settings, Scenario::paper(), "the restore was one undo step");
}
