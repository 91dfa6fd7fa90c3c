//! The sorted cell list finds exactly the pairs an all-pairs search finds, for random
//! boxes (down to the smallest allowed, two cutoffs across), cutoffs and positions,
//! including particles on the periodic seam and coincident particles, and partners a hair
//! inside the cutoff across the faces the stencil's pruning decides on.

use proptest::prelude::*;
use riser_kernels::cells::GridError;
use riser_kernels::neighbours::Cutoff;
use riser_kernels::{CellGrid, NeighbourList, Particles, PeriodicBox};
use std::collections::BTreeSet;

/// Every pair closer than `cutoff(i, j)`, by ids, from an all-pairs search.
fn brute_force(p: &Particles, bx: &PeriodicBox, cutoff: impl Fn(usize, usize) -> f64) -> BTreeSet<(u64, u64)> {
    let mut pairs = BTreeSet::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let d = [p.x[j] - p.x[i], p.y[j] - p.y[i], p.z[j] - p.z[i]];
            let s2: f64 = (0..3).map(|a| PeriodicBox::minimum_image(d[a], bx.length[a], bx.half[a]).powi(2)).sum();
            let c = cutoff(i, j);
            if s2 < c * c {
                pairs.insert((p.id[i].min(p.id[j]), p.id[i].max(p.id[j])));
            }
        }
    }
    pairs
}

/// The list's pairs, by ids.
fn listed(list: &NeighbourList, p: &Particles) -> BTreeSet<(u64, u64)> {
    (0..list.pair_count())
        .map(|k| {
            let (a, b) = (p.id[list.pair_i[k] as usize], p.id[list.pair_j[k] as usize]);
            (a.min(b), a.max(b))
        })
        .collect()
}

/// The cell list over `p` lists exactly the pairs an all-pairs search finds within `cutoff`.
fn lists_all_pairs(mut p: Particles, bx: &PeriodicBox, cutoff: f64) -> Result<(), TestCaseError> {
    let expected = brute_force(&p, bx, |_, _| cutoff);
    let mut grid = CellGrid::new(bx, cutoff, p.len()).unwrap();
    let mut list = NeighbourList::default();
    list.rebuild(&mut grid, &mut p, bx, Cutoff::Uniform(cutoff), &mut Vec::new());
    prop_assert_eq!(&listed(&list, &p), &expected);
    Ok(())
}

/// Positions as fractions of the box: plain uniform, on the seam (0 or exactly L), one
/// hair inside it, or a copy of an earlier particle (coincident).
fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => 0.0f64..1.0,
        1 => Just(0.0),
        1 => Just(1.0),
        1 => Just(1.0 - 1e-12),
        1 => Just(1e-12),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Particles of several sizes: the list holds exactly the pairs closer than their own
    /// r_i + r_j + the margin, on a grid sized for the largest pair.
    #[test]
    fn per_pair_cutoff_lists_exactly_the_pairs_within_their_own_reach(
        edges in prop::array::uniform3(2.0f64..9.0),
        cutoff in 1e-6f64..1e-2,
        particles in prop::collection::vec((prop::array::uniform3(coordinate()), 0.02f64..0.4), 0..300),
    ) {
        let length = edges.map(|e| e * cutoff);
        let bx = PeriodicBox::new(length);
        let mut p = Particles::with_capacity(particles.len());
        for (id, (f, r)) in particles.iter().enumerate() {
            p.push(id as u64, [0, 1, 2].map(|a| f[a] * length[a]), [0.0; 3], r * cutoff, 1.0);
        }
        let largest = p.radius.iter().fold(0.0f64, |a, &r| a.max(r));
        let beyond = cutoff - 2.0 * largest;
        let expected = brute_force(&p, &bx, |i, j| p.radius[i] + p.radius[j] + beyond);
        let mut grid = CellGrid::new(&bx, cutoff, p.len()).unwrap();
        let mut list = NeighbourList::default();
        list.rebuild(&mut grid, &mut p, &bx, Cutoff::PerPair { beyond_contact: beyond }, &mut Vec::new());
        let found = listed(&list, &p);
        prop_assert_eq!(found.len(), list.pair_count(), "a pair was listed twice");
        prop_assert_eq!(&found, &expected);
    }

    #[test]
    fn cell_list_pairs_equal_all_pairs(
        edges in prop::array::uniform3(2.0f64..9.0),
        cutoff in 1e-6f64..1e-2,
        fractions in prop::collection::vec(prop::array::uniform3(coordinate()), 0..300),
        copies in prop::collection::vec(any::<prop::sample::Index>(), 0..10),
    ) {
        let length = edges.map(|e| e * cutoff);
        let bx = PeriodicBox::new(length);
        let mut p = Particles::with_capacity(fractions.len() + copies.len());
        for (id, f) in fractions.iter().enumerate() {
            p.push(id as u64, [0, 1, 2].map(|a| f[a] * length[a]), [0.0; 3], 0.1 * cutoff, 1.0);
        }
        let n = p.len();
        if n > 0 {
            for (k, c) in copies.iter().enumerate() {
                let src = c.index(n);
                p.push((n + k) as u64, [p.x[src], p.y[src], p.z[src]], [0.0; 3], 0.1 * cutoff, 1.0);
            }
        }
        let expected = brute_force(&p, &bx, |_, _| cutoff);
        let mut grid = CellGrid::new(&bx, cutoff, p.len()).unwrap();
        let mut list = NeighbourList::default();
        let mut scratch = Vec::new();
        list.rebuild(&mut grid, &mut p, &bx, Cutoff::Uniform(cutoff), &mut scratch);
        let found = listed(&list, &p);
        prop_assert_eq!(found.len(), list.pair_count(), "a pair was listed twice");
        prop_assert_eq!(&found, &expected);
        // Each particle's pairs are indexed by partner id, in order.
        for q in 0..p.len() {
            let partners: Vec<u64> = list.refs[list.ref_start[q] as usize..list.ref_start[q + 1] as usize]
                .iter()
                .map(|&r| {
                    let k = (r >> 1) as usize;
                    p.id[if r & 1 == 1 { list.pair_i[k] } else { list.pair_j[k] } as usize]
                })
                .collect();
            prop_assert!(partners.windows(2).all(|w| w[0] < w[1]));
        }
    }

    /// Coarse cells (a dilute box) are pruned to the faces a particle can reach across:
    /// partners a hair inside the cutoff, in any direction, across any face or edge of
    /// the cell and across the periodic seam, are all still listed.
    #[test]
    fn pruned_coarse_cells_keep_pairs_just_inside_the_cutoff(
        edges in prop::array::uniform3(2.0f64..12.0),
        cutoff in 1e-6f64..1e-2,
        pairs in prop::collection::vec(
            (prop::array::uniform3(coordinate()), prop::array::uniform3(-1.0f64..1.0), 0.0f64..1e-9),
            1..40,
        ),
    ) {
        let length = edges.map(|e| e * cutoff);
        let bx = PeriodicBox::new(length);
        let mut p = Particles::with_capacity(2 * pairs.len());
        for (k, (f, direction, shortfall)) in pairs.iter().enumerate() {
            let norm = direction.iter().map(|d| d * d).sum::<f64>().sqrt().max(1e-3);
            let at = [0, 1, 2].map(|a| f[a] * length[a]);
            let partner = [0, 1, 2].map(|a| PeriodicBox::wrap(at[a] + direction[a] / norm * cutoff * (1.0 - shortfall), length[a]));
            p.push(2 * k as u64, at, [0.0; 3], 0.1 * cutoff, 1.0);
            p.push(2 * k as u64 + 1, partner, [0.0; 3], 0.1 * cutoff, 1.0);
        }
        lists_all_pairs(p, &bx, cutoff)?;
    }

    /// The pruning's edge: a particle a hair less than one cutoff inside a cell face,
    /// its partner a hair less than one cutoff away across that face (and the seam).
    #[test]
    fn partners_across_a_face_from_the_edge_of_the_reach_are_listed(
        edges in prop::array::uniform3(2.0f64..12.0),
        cutoff in 1e-6f64..1e-2,
        faces in prop::collection::vec((0usize..3, 0.0f64..1.0, prop::array::uniform3(0.0f64..1.0), -12.0f64..-3.0), 1..40),
        scatter in 0usize..400,
    ) {
        let length = edges.map(|e| e * cutoff);
        let bx = PeriodicBox::new(length);
        let count = 2 * faces.len() + scatter;
        let dims = CellGrid::new(&bx, cutoff, count).unwrap().dims;
        let mut p = Particles::with_capacity(count);
        for (k, &(axis, face, f, depth)) in faces.iter().enumerate() {
            // Inside by cutoff (1 - u), partner cutoff (1 - u/2) below: across the face.
            let u = 10f64.powf(depth);
            let mut at = [0, 1, 2].map(|a| f[a] * length[a]);
            let face = (face * dims[axis] as f64).floor() * length[axis] / dims[axis] as f64;
            at[axis] = PeriodicBox::wrap(face + cutoff * (1.0 - u), length[axis]);
            let mut partner = at;
            partner[axis] = PeriodicBox::wrap(at[axis] - cutoff * (1.0 - 0.5 * u), length[axis]);
            p.push(2 * k as u64, at, [0.0; 3], 0.1 * cutoff, 1.0);
            p.push(2 * k as u64 + 1, partner, [0.0; 3], 0.1 * cutoff, 1.0);
        }
        for k in 0..scatter {
            // Filler, so the grid's coarsening varies; placed by a fixed hash of k.
            let h = [0.618_033_988_75, 0.754_877_666_25, 0.569_840_290_99].map(|g: f64| (g * (k + 1) as f64).fract());
            p.push((2 * faces.len() + k) as u64, [0, 1, 2].map(|a| h[a] * length[a]), [0.0; 3], 0.1 * cutoff, 1.0);
        }
        lists_all_pairs(p, &bx, cutoff)?;
    }

    /// The sort order depends only on positions and ids, never on the order before.
    #[test]
    fn sort_order_is_independent_of_storage_order(
        fractions in prop::collection::vec(prop::array::uniform3(coordinate()), 1..200),
        seed in any::<u64>(),
    ) {
        let length = [1.0, 3.0, 1.5];
        let bx = PeriodicBox::new(length);
        let mut p = Particles::with_capacity(fractions.len());
        for (id, f) in fractions.iter().enumerate() {
            p.push(id as u64, [0, 1, 2].map(|a| f[a] * length[a]), [id as f64, 0.0, 0.0], 0.01, 1.0);
        }
        let mut shuffled = p.clone();
        let mut order: Vec<u32> = (0..p.len() as u32).collect();
        let mut rng = riser::sim::rng::Rng::new(seed);
        for k in (1..order.len()).rev() {
            order.swap(k, (rng.next_u64() % (k as u64 + 1)) as usize);
        }
        let mut scratch = Vec::new();
        shuffled.permute(&order, &mut scratch);
        let sorted = |mut q: Particles| {
            let mut grid = CellGrid::new(&bx, 0.1, q.len()).unwrap();
            let mut list = NeighbourList::default();
            list.rebuild(&mut grid, &mut q, &bx, Cutoff::Uniform(0.1), &mut Vec::new());
            q
        };
        prop_assert_eq!(sorted(p), sorted(shuffled));
    }
}

#[test]
fn a_box_under_two_cutoffs_is_refused_with_the_numbers() {
    let err = CellGrid::new(&PeriodicBox::new([1.0, 0.15, 1.0]), 0.1, 10).unwrap_err();
    assert_eq!(err, GridError::BoxTooSmall { axis: 1, length: 0.15, cutoff: 0.1 });
    let message = err.to_string();
    assert!(message.contains("box edge y") && message.contains("2e-1"), "{message}");
}
