//! The lane-batch kernel per controller and integrator (plain and recording), and the
//! Lyapunov solve.
//! Throughput is reported in lane-steps (elements) per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ridemap_engine::Vehicle;
use ridemap_engine::control::{Bounds, Control, DamperLaw, WithLaw};
use ridemap_engine::integrators::{LaneBatch, Mode, Scheme};
use ridemap_engine::model::QuarterCar;
use ridemap_engine::roads::{RoadModel, WhiteRoad};
use std::hint::black_box;

const POINTS: usize = 256;
const STEPS: usize = 4096;

fn points() -> Vec<(f64, f64)> {
    (0..POINTS).map(|i| (1e2 * 1.03f64.powi(i as i32), 1e5 / 1.03f64.powi(i as i32))).collect()
}

fn bench_law<L: DamperLaw>(c: &mut Criterion) {
    let plant = Vehicle::default().plant();
    let mut road = vec![0.0; STEPS];
    WhiteRoad::new(0.01).unwrap().stream(1, 0, 1e-4).fill(&mut road);
    let mut group = c.benchmark_group(format!("kernel/{}", L::INFO.name));
    group.throughput(Throughput::Elements((POINTS * STEPS) as u64));
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let mut batch = LaneBatch::new(plant, &points(), Bounds::default(), 1e-4);
        group.bench_function(scheme.name(), |b| {
            b.iter(|| batch.advance::<L, _>(scheme, black_box(&road), Mode::ACCUMULATE));
        });
    }
    // As in a map's cells: recording triangular averages every 200 steps.
    let mut batch = LaneBatch::new(plant, &points(), Bounds::default(), 1e-4);
    batch.record_every(200);
    let mut records = Vec::new();
    group.bench_function("euler_recording", |b| {
        b.iter(|| {
            batch.advance::<L, _>(Scheme::Euler, black_box(&road), Mode::RECORD);
            batch.take_records_into(&mut records);
            black_box(&records);
        });
    });
    group.finish();
}

/// Every registered law.
fn kernels(c: &mut Criterion) {
    struct Bench<'a>(&'a mut Criterion);
    impl WithLaw for Bench<'_> {
        type Output = ();
        fn run<L: DamperLaw>(self) {
            bench_law::<L>(self.0);
        }
    }
    for law in Control::ALL {
        law.dispatch(Bench(c));
    }
}

fn lyapunov(c: &mut Criterion) {
    let car = QuarterCar::new(1e4, 1e3).unwrap();
    c.bench_function("analytic/mean_squares", |b| {
        b.iter(|| black_box(&car).mean_squares().unwrap())
    });
}

criterion_group!(benches, kernels, lyapunov);
criterion_main!(benches);
