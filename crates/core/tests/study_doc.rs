//! The study format of docs/studies.md, checked once, in the core that implements it: the
//! worked example's runs, ids and canonical document (committed in the doc, so that result
//! tables written before keep resuming), the random numbers behind sampled axes, and the
//! order of a Latin hypercube's strata. Needs dist/ (`./build-fmu`) for the FMUs' model
//! descriptions; skipped without it unless WEBTENSION_REQUIRE_FMUS=1.

use webtension_core::pair::Pair;
use webtension_core::study::{self, Infos, SplitMix64, Val};

#[path = "../../../tests/common/mod.rs"]
mod common;

const GUIDS: [(&str, &str); 2] =
    [("plant", "{00000000-0000-0000-0000-00000000aaaa}"), ("controller", "{00000000-0000-0000-0000-00000000bbbb}")];

fn section(doc: &str, title: &str) -> String {
    let start = doc.find(&format!("## {title}")).expect("the section");
    let end = doc[start + 1..].find("\n## ").map(|e| start + 1 + e).unwrap_or(doc.len());
    doc[start..end].to_string()
}

/// (index, id, t_ref, C_u) of the worked example's table: `| 0 | `133b...` | 2.941995 | 0.035... |`.
fn documented_runs(section: &str) -> Vec<(usize, String, f64, f64)> {
    section
        .lines()
        .filter_map(|l| {
            let cells: Vec<&str> = l.strip_prefix("| ")?.strip_suffix(" |")?.split(" | ").collect();
            let [i, id, t, c] = cells.as_slice() else { return None };
            let id = id.strip_prefix('`')?.strip_suffix('`')?;
            Some((i.parse().ok()?, id.to_string(), t.parse().ok()?, c.parse().ok()?))
        })
        .collect()
}

/// SplitMix64 written out again from the document's formula (an independent copy).
fn draws(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_add(0x9E3779B97F4A7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
            ((z ^ (z >> 31)) >> 11) as f64 * 2f64.powi(-53)
        })
        .collect()
}

#[test]
fn worked_example_runs_ids_and_canonical_document_are_the_documented_ones() {
    let (Some(plant), Some(controller)) = (common::fmu("WebPlant"), common::fmu("TensionController")) else {
        return;
    };
    let doc = std::fs::read_to_string(common::repo().join("docs/studies.md")).expect("docs/studies.md");
    let worked = section(&doc, "Worked example");
    let table = documented_runs(&worked);
    assert_eq!(table.len(), 4, "the worked example's table");

    let mut pair = Pair::open(&plant, &controller, Default::default(), false).expect("the FMUs");
    pair.plant_md.guid = GUIDS[0].1.into();
    pair.controller_md.guid = GUIDS[1].1.into();
    let infos = Infos { plant: &pair.plant_md, controller: &pair.controller_md, coupling: &pair.coupling };
    let s = study::load_study(&common::repo().join("docs/examples/example.toml")).expect("example.toml");
    let runs = study::plan(&s, &infos).expect("the plan");
    assert_eq!(runs.len(), table.len());
    for (r, (i, id, t_ref, c_u)) in runs.iter().zip(&table) {
        assert_eq!((r.index, &r.run_id), (*i, id), "run {i}");
        let values = [("controller.tension_ref".to_string(), Val::Real(*t_ref)), ("plant.C_u".into(), Val::Real(*c_u))];
        assert_eq!(r.values, values, "run {i}");
    }

    // the canonical document of run 0, as documented, is what the core hashes
    let marker = "The canonical document of run 0 (one line):\n\n```\n";
    let start = worked.find(marker).expect("the documented document") + marker.len();
    let documented = &worked[start..start + worked[start..].find("\n```").unwrap()];
    let d = study::run_document("Case4", &runs[0].values, 10.0, 0.001, &GUIDS, &Default::default());
    assert_eq!(d, documented);
    assert_eq!(study::run_id("Case4", &runs[0].values, 10.0, 0.001, &GUIDS, &Default::default()), "133b56dab53c1b2a");
    // the sampled C_u of run 0 by the document's rules: Fisher-Yates for n = 2 swaps, perm = [1, 0]
    let u = draws(7, 2);
    assert_eq!((u[0] * 2.0) as usize, 0);
    let c_u = 30.0 * 0.001 + (40.0 * 0.001 - 30.0 * 0.001) * ((1.0 + u[1]) / 2.0);
    assert_eq!(runs[0].values[1].1, Val::Real(c_u));
}

#[test]
fn splitmix64_gives_the_reference_outputs() {
    let mut g = SplitMix64::new(0);
    let first: Vec<u64> = (0..3).map(|_| g.next_u64()).collect();
    assert_eq!(first, [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]);
    let mut g = SplitMix64::new(7);
    assert_eq!((0..3).map(|_| g.next_double()).collect::<Vec<_>>(), draws(7, 3));
}

#[test]
fn a_latin_hypercube_has_one_sample_per_stratum_and_is_seeded() {
    for n in [1, 7, 50] {
        let u = study::unit_samples("lhs", n, 3, 11);
        for j in 0..3 {
            let mut strata: Vec<usize> = u.iter().map(|row| (row[j] * n as f64) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "n = {n}, axis {j}");
        }
        assert_eq!(study::unit_samples("lhs", n, 3, 11), u);
        assert!(n == 1 || study::unit_samples("lhs", n, 3, 12) != u);
    }
}

#[test]
fn monte_carlo_draws_in_the_documented_order() {
    let u = study::unit_samples("mc", 2, 2, 3);
    assert_eq!(u.concat(), draws(3, 4));
}

#[test]
fn the_coupled_run_document_of_studies_md() {
    // docs/studies.md, "Run ids": run 0 of the worked example with tension = web_force in kN
    let doc = std::fs::read_to_string(common::repo().join("docs/studies.md")).expect("docs/studies.md");
    let start = doc.find("```\n{\"case\":\"Case4\",\"coupling\"").expect("the coupled document") + 4;
    let documented = &doc[start..start + doc[start..].find("\n```").unwrap()];
    let after = &doc[start + documented.len()..];
    let marker = "whose id is `";
    let at = after.find(marker).expect("its id") + marker.len();
    let id = &after[at..at + 16];
    let alias = |name: &str, factor: f64| webtension_core::contract::Alias {
        name: name.into(),
        factor,
        offset: 0.0,
        unit: "N",
        shown_unit: String::new(),
    };
    let coupling: webtension_core::contract::Aliases = [("tension".to_string(), alias("web_force", 1000.0))].into();
    let values = [
        ("controller.tension_ref".to_string(), Val::Real(0.3 * 9.80665)),
        ("plant.C_u".into(), Val::Real(0.03508394147264078)),
    ];
    assert_eq!(study::run_document("Case4", &values, 10.0, 0.001, &GUIDS, &coupling), documented);
    assert_eq!(study::run_id("Case4", &values, 10.0, 0.001, &GUIDS, &coupling), id);
}

#[test]
fn a_plan_lists_every_problem_as_a_typed_variant() {
    use study::{Raw, Study, StudyProblem};
    let (Some(plant), Some(controller)) = (common::fmu("WebPlant"), common::fmu("TensionController")) else {
        return;
    };
    let pair = Pair::open(&plant, &controller, Default::default(), false).expect("the FMUs");
    let infos = Infos { plant: &pair.plant_md, controller: &pair.controller_md, coupling: &pair.coupling };
    let s = |k: &str, v: &str| (k.to_string(), Raw::Str(v.into()));
    let study = Study {
        set: vec![s("controller.C_hatt", "0.1"), s("controller.tension_ref", "2 V"), s("controller.b_hat", "-1")],
        stop_time: 1.0,
        step_size: 0.3,
        method: "sobol".into(),
        ..Default::default()
    };
    let e = study::plan(&study, &infos).expect_err("five problems");
    let p = &e.problems;
    assert!(p.contains(&StudyProblem::NotWholeSteps { stop: 1.0, step: 0.3 }), "{e}");
    assert!(p.contains(&StudyProblem::Method { method: "sobol".into() }), "{e}");
    assert!(
        p.iter().any(|p| matches!(p, StudyProblem::NoVariable { variable, hint, .. }
            if variable == "C_hatt" && hint.contains("C_hat"))),
        "{e}"
    );
    assert!(
        p.iter().any(|p| matches!(p, StudyProblem::Unit { place, source: webtension_core::units::UnitError::Dimension { .. }, .. }
            if place == "set controller.tension_ref")),
        "{e}"
    );
    assert!(
        p.iter().any(|p| matches!(p, StudyProblem::Bound { side: "below", bound: "min", limit, .. } if *limit == 0.0)),
        "{e}"
    );
    let unknown = Study { case: "Case9".into(), ..Default::default() };
    assert!(matches!(&study::plan(&unknown, &infos).expect_err("no Case9").problems[..],
        [StudyProblem::UnknownCase { case, .. }] if case == "Case9"));
}

#[test]
fn a_result_table_of_another_study_is_refused_as_a_typed_error() {
    use webtension_core::sweep::{Store, TableError};
    let (Some(plant), Some(controller)) = (common::fmu("WebPlant"), common::fmu("TensionController")) else {
        return;
    };
    let pair = Pair::open(&plant, &controller, Default::default(), false).expect("the FMUs");
    let infos = Infos { plant: &pair.plant_md, controller: &pair.controller_md, coupling: &pair.coupling };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.parquet");
    let first = study::Study::default();
    let runs = study::plan(&first, &infos).expect("plan");
    assert!(Store::new(&out, &first, &pair, &runs).open().expect("a new table").is_empty());
    let other = study::Study { stop_time: 5.0, ..Default::default() };
    let runs = study::plan(&other, &infos).expect("plan");
    let e = Store::new(&out, &other, &pair, &runs).open().expect_err("another study");
    let TableError::OtherStudy { keys, changes, .. } = &e else { panic!("{e:?}") };
    assert_eq!(keys, &["stop_time"]);
    assert_eq!(changes, &["stop_time was 10.0, now 5.0"]);
}
