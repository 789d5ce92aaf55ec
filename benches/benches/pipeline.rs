//! The pipeline around the kernel: Welch spectra of one point-run, the analytic
//! (Lyapunov) map of the default grid, and a small whole map.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ridemap_engine::cells::RunSpectra;
use ridemap_engine::model::PeakSearch;
use ridemap_engine::optimize::{Grid, LogAxis};
use ridemap_engine::plan::Planner;
use ridemap_engine::roads::{RoadModel, WhiteRoad};
use ridemap_engine::spec::study_road;
use ridemap_engine::spectral::Welch;
use ridemap_engine::{LawRun, MapSpec, Vehicle, evaluate};
use std::hint::black_box;

/// One point-run of the default map: 600 s at 50 Hz (30 000 samples), 16 384-sample
/// segments, road against `x_s` and `x_u`.
fn welch_point_run(c: &mut Criterion) {
    let n = 30_000;
    let road = WhiteRoad::new(1.0).unwrap();
    let mut z = vec![0.0; n];
    road.stream(1, 0, 0.02).fill(&mut z);
    let xs: Vec<f64> = z.windows(3).map(|w| 0.5 * w[0] + 0.3 * w[1] + 0.2 * w[2]).collect();
    let xu: Vec<f64> = z.windows(3).map(|w| 0.2 * w[0] - 0.1 * w[1] + 0.4 * w[2]).collect();
    let z = &z[..xs.len()];
    let welch = Welch { segment_len: 16_384, ..Welch::default() };
    let mut group = c.benchmark_group("welch");
    group.throughput(Throughput::Elements(1));
    group.bench_function("point_run_600s", |b| {
        b.iter(|| RunSpectra::new(&welch, black_box(z), &xs, &xu, 0.02).unwrap())
    });
    group.finish();
}

/// Every exact passive objective (Lyapunov mean squares, roadhold and peak searches) on
/// the default 41 × 41 grid, as `ridemap map` computes them.
fn analytic_map(c: &mut Criterion) {
    let axis = LogAxis::new(1e2, 1e5, 41).unwrap();
    let cells = Grid { ks: axis, cs: axis }.cells();
    let search = PeakSearch::default();
    let road = study_road();
    let vehicle = Vehicle::default();
    let mut group = c.benchmark_group("analytic");
    group.sample_size(10);
    group.throughput(Throughput::Elements(cells.len() as u64));
    group.bench_function("map_41x41", |b| {
        b.iter(|| {
            for &(ks, cs) in &cells {
                let car = vehicle.at(ks, cs).build().unwrap();
                black_box(
                    Planner::new(&*road)
                        .estimator()
                        .passive(car, &*road, &search)
                        .values()
                        .unwrap(),
                );
            }
        })
    });
    group.finish();
}

/// A small whole map: 9 × 9 cells, all three controllers, 2 runs × 30 s.
fn small_map(c: &mut Criterion) {
    let axis = LogAxis::new(1e2, 1e5, 9).unwrap();
    let spec = MapSpec {
        grid: Grid { ks: axis, cs: axis },
        runs: 2,
        laws: MapSpec::default().laws.iter().map(|r| LawRun { duration: 30.0, ..*r }).collect(),
        ..MapSpec::default()
    };
    let mut group = c.benchmark_group("map");
    group.sample_size(10);
    group.bench_function("small_9x9_3laws_2x30s", |b| {
        b.iter(|| evaluate(black_box(&spec), |_| {}, &|_| {}).unwrap())
    });
    group.finish();
}

criterion_group!(benches, welch_point_run, analytic_map, small_map);
criterion_main!(benches);
