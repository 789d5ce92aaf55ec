//! The bounds study (MISSION §11): at floor = ceiling = 1 a semi-active law is the passive
//! damper (100 %, no spread); the study's bounds in the sweep are the map's cell, bit for
//! bit.

use ridemap_engine::bounds::{BoundsSpec, bounds_study};
use ridemap_engine::control::Control;
use ridemap_engine::objectives::{RMS_H1, ROADHOLD, STUDY};
use ridemap_engine::optimize::LogAxis;
use ridemap_engine::simulate::estimate_cells;
use ridemap_engine::{BurnIn, LawRun, MapSpec};

#[test]
fn bounds_sweep_reduces_to_passive_and_to_the_study() {
    for law in [Control::Skyhook, Control::GroundhookOnOff] {
        let map = MapSpec { runs: 3, ..MapSpec::default() };
        let run = LawRun { law, duration: 40.0 };
        let mut spec = BoundsSpec::new(map.clone(), run, (2e4, 1500.0));
        spec.floors = LogAxis::new(0.5, 1.0, 2).unwrap();
        spec.ceilings = LogAxis::new(1.0, 1.5, 2).unwrap();
        let r = bounds_study(&spec).unwrap();
        assert_eq!(r.cells.len(), 4);
        let unit = r.cells.iter().find(|c| c.floor == 1.0 && c.ceiling == 1.0).unwrap();
        for o in STUDY {
            assert_eq!(unit.objectives[o], r.passive[o], "{law} {}", o.name);
            if let Some(p) = unit.percent[o] {
                assert_eq!((p.value, p.se), (100.0, 0.0), "{law} {}", o.name);
            }
        }
        // The study's (0.5, 1.5): the law's own cell at the default bounds.
        let study = r.cells.iter().find(|c| c.floor == 0.5 && c.ceiling == 1.5).unwrap();
        let mut params = map.sim_params(run);
        params.burn_in = BurnIn::Seconds(r.burn_in);
        let cell = estimate_cells(map.vehicle, &[(2e4, 1500.0)], &params, &map.spectral).unwrap();
        assert_eq!(study.objectives, cell.cells[0].objectives);
        assert!(study.percent[&RMS_H1].is_some() && study.percent[&ROADHOLD].is_some());
    }
    let e = bounds_study(&BoundsSpec::new(
        MapSpec::default(),
        LawRun { law: Control::Passive, duration: 40.0 },
        (2e4, 1500.0),
    ))
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("`control` = passive is out of range: must be a semi-active law"), "{e}");
}
