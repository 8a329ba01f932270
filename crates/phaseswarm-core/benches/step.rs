//! Criterion benchmarks: one step of the narrow passage, a whole 200 s run, and the QP.
use criterion::Throughput;
use criterion::{Criterion, criterion_group, criterion_main};
use phaseswarm_core::neighbors::NeighborGrid;
use phaseswarm_core::qp::{self, HalfPlane};
use phaseswarm_core::scenario::{narrow_passage, scaled_passage};
use phaseswarm_core::{Method, Simulation, Vec2};
use std::hint::black_box;

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("narrow_passage_step");
    for m in [Method::Forces, Method::Cbf, Method::CbfCos] {
        let mut s = narrow_passage();
        s.method = m;
        let mut sim = Simulation::new(&s).unwrap();
        // Warm up into the interesting part of the run (robots near the gap).
        for _ in 0..1000 {
            sim.decide();
            sim.apply();
        }
        g.bench_function(m.name(), |b| {
            b.iter(|| {
                sim.decide();
                black_box(sim.measure());
                sim.apply();
            })
        });
    }
    g.finish();
}

fn scaled_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaled_passage_step_cbf_cos");
    g.sample_size(20);
    for n in [20usize, 1_000, 10_000] {
        let mut sim = Simulation::new(&scaled_passage(n)).unwrap();
        for _ in 0..20 {
            sim.decide();
            sim.apply();
        }
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(format!("{n}_robots"), |b| {
            b.iter(|| {
                sim.decide();
                black_box(sim.measure());
                sim.apply();
            })
        });
    }
    g.finish();
}

fn neighbor_grid(c: &mut Criterion) {
    let mut g = c.benchmark_group("neighbor_grid_rebuild");
    for n in [1_000usize, 10_000, 100_000] {
        let positions = scaled_passage(n).robots;
        let mut grid = NeighborGrid::new();
        grid.rebuild(&positions, 1.5);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(format!("{n}_robots"), |b| {
            b.iter(|| grid.rebuild(black_box(&positions), 1.5))
        });
    }
    g.finish();
}

fn full_run(c: &mut Criterion) {
    let mut g = c.benchmark_group("narrow_passage_run_200s");
    g.sample_size(10);
    for m in [Method::Cbf, Method::CbfCos] {
        let mut s = narrow_passage();
        s.method = m;
        g.bench_function(m.name(), |b| {
            b.iter(|| black_box(Simulation::new(&s).unwrap().run(&mut ())))
        });
    }
    g.finish();
}

fn qp_solve(c: &mut Criterion) {
    let mut g = c.benchmark_group("qp");
    for n in [4usize, 8, 16] {
        // Rows tangent to a circle of radius 1 around the origin, û far outside: many active.
        let rows: Vec<HalfPlane> = (0..n)
            .map(|k| {
                let a = Vec2::new(1.0, 0.0).rotated(k as f64 * 0.7);
                HalfPlane::new(a * 0.04, 0.04)
            })
            .collect();
        let u_hat = Vec2::new(3.0, 2.0);
        g.bench_function(format!("{n}_rows"), |b| {
            b.iter(|| black_box(qp::solve(black_box(u_hat), black_box(&rows))))
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    step,
    scaled_step,
    neighbor_grid,
    full_run,
    qp_solve
);
criterion_main!(benches);
