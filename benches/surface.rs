//! Cost of Loop evaluation, tabulation and geometric measures at levels 3 and 4.
//! Run: `cargo bench --bench surface`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rbcflow::measures::Measures;
use rbcflow::shapes::{Axis, ShapeKind, ShapeSpec};
use rbcflow::tabulate::{QuadratureParams, Tabulation};

fn bench(c: &mut Criterion) {
    for level in [3usize, 4] {
        let shape = ShapeSpec {
            kind: ShapeKind::Biconcave,
            axis: Axis::Z,
            level,
        }
        .build()
        .unwrap();
        let surface = &shape.surface;
        let mesh = surface.mesh();
        let regular = (0..mesh.n_triangles())
            .find(|&t| mesh.triangles()[t].iter().all(|&v| mesh.valence(v) == 6))
            .unwrap();
        let irregular = (0..mesh.n_triangles())
            .find(|&t| mesh.valence(mesh.triangles()[t][0]) == 5)
            .unwrap();
        let mut g = c.benchmark_group(format!("level{level}"));
        g.bench_function("basis_regular", |b| {
            b.iter(|| surface.basis(black_box(regular), 0.2, 0.3).unwrap())
        });
        g.bench_function("basis_valence5_at_1e-3", |b| {
            b.iter(|| surface.basis(black_box(irregular), 5e-4, 5e-4).unwrap())
        });
        g.bench_function("point_from_basis", |b| {
            let basis = surface.basis(regular, 0.2, 0.3).unwrap();
            b.iter(|| basis.point(black_box(&shape.control)).mean_curvature())
        });
        g.sample_size(10);
        g.bench_function("tabulate_degree8", |b| {
            b.iter(|| Tabulation::new(surface, QuadratureParams::default()).unwrap())
        });
        let tab = Tabulation::new(surface, QuadratureParams::default()).unwrap();
        g.bench_function("measures_degree8", |b| {
            b.iter(|| Measures::compute(&tab, black_box(&shape.control)))
        });
        g.bench_function("build_biconcave", |b| {
            b.iter(|| {
                ShapeSpec {
                    kind: ShapeKind::Biconcave,
                    axis: Axis::Z,
                    level,
                }
                .build()
                .unwrap()
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
