//! The diagnostics of physics.md §10 on inputs with known answers: heterogeneity index,
//! agglomerates, granular temperatures, the impact histogram with Eq. 1, and block
//! averaging.

use proptest::prelude::*;
use riser::analysis::{
    agglomerates, block_average, bonded_contacts, heterogeneity_index, psi_model, velocity_moments, AnalysisError,
    ImpactHistogram, S11_OVER_D2, S12_OVER_D2, T_C_CRIT, V_A_CRIT, V_B_CRIT,
};
use riser::sim::history::{pair_key, ContactHistory, ContactRecord};
use riser::sim::rng::Rng;
use riser_kernels::Particles;

const D: f64 = 1e-4;
const BIN: f64 = 10.0 * D;

// ---------------------------------------------------------------------------------------
// Heterogeneity index
// ---------------------------------------------------------------------------------------

fn columns(points: &[[f64; 3]]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    (
        points.iter().map(|p| p[0]).collect(),
        points.iter().map(|p| p[1]).collect(),
        points.iter().map(|p| p[2]).collect(),
    )
}

fn d_of(points: &[[f64; 3]], box_size: [f64; 3], bin: f64) -> riser::analysis::Heterogeneity {
    let (x, y, z) = columns(points);
    heterogeneity_index((&x, &y, &z), box_size, bin).expect("valid binning")
}

/// `per_bin` particles in every bin of an nx × ny × nz grid, at random places inside it.
fn uniform_filling(grid: [usize; 3], per_bin: usize, bin: f64, rng: &mut Rng) -> Vec<[f64; 3]> {
    let mut points = Vec::new();
    for k in 0..grid[2] {
        for j in 0..grid[1] {
            for i in 0..grid[0] {
                for _ in 0..per_bin {
                    let cell = [i, j, k];
                    points.push(std::array::from_fn(|a| (cell[a] as f64 + 0.01 + 0.98 * rng.uniform()) * bin));
                }
            }
        }
    }
    points
}

fn random_placement(n: usize, box_size: [f64; 3], rng: &mut Rng) -> Vec<[f64; 3]> {
    (0..n).map(|_| std::array::from_fn(|a| rng.uniform() * box_size[a])).collect()
}

/// Mean and spread of D for N particles placed at random in K bins (m = N/K).
///
/// The counts are multinomial, so X = Σ_b (N_b − m)²/m is Pearson's statistic with
/// E X = K − 1 and Var X = 2(K − 1)(1 − 1/N) exactly. In counts D = (s − √m)/m with
/// s = √(m X/K), i.e. D = (√(X/K) − 1)/√m. Expanding √X to second order in
/// δ = X/(K−1) − 1 (Var δ = 2(1 − 1/N)/(K − 1)):
///   E D ≈ [√((K−1)/K) (1 − Var δ/8) − 1]/√m,   sd D ≈ √((K−1)/K) √(Var δ)/(2√m) ≈ 1/√(2N).
fn random_d_moments(n: usize, k: usize) -> (f64, f64) {
    let (n, k) = (n as f64, k as f64);
    let m = n / k;
    let var_delta = 2.0 * (1.0 - 1.0 / n) / (k - 1.0);
    let shrink = ((k - 1.0) / k).sqrt();
    ((shrink * (1.0 - var_delta / 8.0) - 1.0) / m.sqrt(), shrink * var_delta.sqrt() / (2.0 * m.sqrt()))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// An exactly uniform filling (k per bin, anywhere inside the bin) has σ = 0, so
    /// D = −σ_p/μ = −1/√k.
    #[test]
    fn uniform_filling_gives_minus_sigma_p_over_mu(
        nx in 1usize..5, ny in 1usize..7, nz in 1usize..5, per_bin in 1usize..6, bin_scale in 0.3f64..3.0, seed in any::<u64>(),
    ) {
        let bin = BIN * bin_scale;
        let grid = [nx, ny, nz];
        let box_size = grid.map(|g| g as f64 * bin);
        let points = uniform_filling(grid, per_bin, bin, &mut Rng::new(seed));
        let h = d_of(&points, box_size, bin);
        prop_assert_eq!(h.bins, grid);
        prop_assert_eq!(h.sigma, 0.0);
        prop_assert!((h.d + h.sigma_p / h.mu).abs() < 1e-12);
        prop_assert!((h.d + 1.0 / (per_bin as f64).sqrt()).abs() < 1e-12, "D = {}", h.d);
        let n = points.len() as f64;
        let volume = box_size.iter().product::<f64>();
        prop_assert!((h.mu / (n / volume) - 1.0).abs() < 1e-12);
        prop_assert!((h.sigma_p / (n / (bin.powi(3) * volume)).sqrt() - 1.0).abs() < 1e-9);
    }

    /// All N particles in one of K bins: σ/μ = √(K − 1) and σ_p/μ = √(K/N), so the
    /// largest possible index is D_max = √(K − 1) − √(K/N).
    #[test]
    fn one_full_bin_gives_the_maximum(
        nx in 1usize..5, ny in 1usize..7, nz in 1usize..5, n in 1usize..300, which in any::<u64>(), seed in any::<u64>(),
    ) {
        let grid = [nx, ny, nz];
        let k = nx * ny * nz;
        let cell = which as usize % k;
        let cell = [cell % nx, (cell / nx) % ny, cell / (nx * ny)];
        let mut rng = Rng::new(seed);
        let points: Vec<[f64; 3]> =
            (0..n).map(|_| std::array::from_fn(|a| (cell[a] as f64 + 0.01 + 0.98 * rng.uniform()) * BIN)).collect();
        let h = d_of(&points, grid.map(|g| g as f64 * BIN), BIN);
        let d_max = (k as f64 - 1.0).sqrt() - (k as f64 / n as f64).sqrt();
        prop_assert!((h.d - d_max).abs() < 1e-12 * (1.0 + d_max.abs()), "D = {}, D_max = {d_max}", h.d);
    }

    /// Moving every particle by whole bins (periodically) permutes the bins: D unchanged.
    /// So does relabelling the particles.
    #[test]
    fn whole_bin_shifts_and_relabelling_leave_d_unchanged(
        shift in (0usize..3, 0usize..12, 0usize..3), n in 10usize..400, seed in any::<u64>(),
    ) {
        let box_size = [3.0 * BIN, 12.0 * BIN, 3.0 * BIN];
        let mut rng = Rng::new(seed);
        let points = random_placement(n, box_size, &mut rng);
        let reference = d_of(&points, box_size, BIN);
        let s = [shift.0, shift.1, shift.2];
        // Shift, wrap, and reverse the order.
        let moved: Vec<[f64; 3]> = points
            .iter()
            .rev()
            .map(|p| std::array::from_fn(|a| (p[a] + s[a] as f64 * BIN) % box_size[a]))
            .collect();
        let h = d_of(&moved, box_size, BIN);
        prop_assert!((h.d - reference.d).abs() < 1e-12, "{} vs {}", h.d, reference.d);
    }
}

/// Random uniform placement in the paper's geometry (W = 30 d, H = 120 d, bins of 10 d,
/// K = 108): D is 0 up to its sampling spread, ≈ 1/√(2N) = 0.011 for N = 4000.
#[test]
fn random_placement_gives_d_near_zero() {
    let box_size = [30.0 * D, 120.0 * D, 30.0 * D];
    let n = 4000;
    let (mean, sd) = random_d_moments(n, 108);
    assert!(mean.abs() < 0.2 * sd, "the bias {mean} is small against the spread {sd}");
    for seed in 0..8 {
        let points = random_placement(n, box_size, &mut Rng::new(seed));
        let h = d_of(&points, box_size, BIN);
        assert_eq!(h.bins, [3, 12, 3]);
        assert!((h.d - mean).abs() < 4.0 * sd, "seed {seed}: D = {} outside {mean} ± 4 × {sd}", h.d);
    }
}

/// Over an ensemble of random placements the mean and spread of D match the
/// multinomial prediction (the reference the ±4σ test above relies on).
#[test]
fn random_placement_spread_matches_the_multinomial_prediction() {
    let box_size = [3.0 * BIN; 3];
    let (n, runs) = (540, 400);
    let (mean, sd) = random_d_moments(n, 27);
    let ds: Vec<f64> = (0..runs)
        .map(|seed| d_of(&random_placement(n, box_size, &mut Rng::new(1000 + seed)), box_size, BIN).d)
        .collect();
    let sample_mean = ds.iter().sum::<f64>() / runs as f64;
    let sample_sd = (ds.iter().map(|d| (d - sample_mean).powi(2)).sum::<f64>() / (runs as f64 - 1.0)).sqrt();
    assert!(
        (sample_mean - mean).abs() < 4.0 * sd / (runs as f64).sqrt(),
        "ensemble mean {sample_mean}, predicted {mean} ± {}",
        sd / (runs as f64).sqrt()
    );
    // Relative spread of a sample sd over 400 runs ≈ 1/√(2 × 399) = 3.5%; allow 4σ.
    assert!((sample_sd / sd - 1.0).abs() < 0.14, "ensemble sd {sample_sd}, predicted {sd}");
}

#[test]
fn positions_on_the_far_face_wrap_to_the_first_bin() {
    let box_size = [2.0 * BIN; 3];
    // One particle on the far corner (≡ the origin) and one inside bin (0,0,0): one
    // bin holds both, the other seven none.
    let h = d_of(&[[2.0 * BIN; 3], [0.5 * BIN; 3]], box_size, BIN);
    let d_max = 7f64.sqrt() - 4f64.sqrt();
    assert!((h.d - d_max).abs() < 1e-12, "D = {}", h.d);
}

#[test]
fn a_box_that_is_not_whole_bins_is_refused_by_name() {
    let (x, y, z) = (vec![0.0], vec![0.0], vec![0.0]);
    let err = heterogeneity_index((&x, &y, &z), [30.0 * D, 125.0 * D, 30.0 * D], BIN).unwrap_err();
    match &err {
        AnalysisError::BoxNotMultipleOfBin { axis, ratio, .. } => {
            assert_eq!(*axis, 1);
            assert!((ratio - 12.5).abs() < 1e-12);
        }
        other => panic!("unexpected {other:?}"),
    }
    let message = err.to_string();
    assert!(message.contains("box edge y") && message.contains("1.25e-2") && message.contains("12.5"), "{message}");
    // Within 1e-9 relative is accepted.
    let h = heterogeneity_index((&x, &y, &z), [30.0 * D * (1.0 + 1e-12), 120.0 * D, 30.0 * D], BIN).unwrap();
    assert_eq!(h.bins, [3, 12, 3]);
    assert!(heterogeneity_index((&x, &y, &z), [30.0 * D * (1.0 + 1e-6), 120.0 * D, 30.0 * D], BIN).is_err());
    assert_eq!(heterogeneity_index((&[], &[], &[]), [BIN; 3], BIN), Err(AnalysisError::NoParticles));
    assert!(matches!(heterogeneity_index((&x, &y, &z), [BIN; 3], 0.0), Err(AnalysisError::InvalidBin { .. })));
    assert!(matches!(
        heterogeneity_index((&x, &[], &z), [BIN; 3], BIN),
        Err(AnalysisError::ColumnLengths { x: 1, y: 0, z: 1 })
    ));
    assert!(matches!(
        heterogeneity_index((&[f64::NAN], &y, &z), [BIN; 3], BIN),
        Err(AnalysisError::NonFinitePosition { index: 0, .. })
    ));
}

// ---------------------------------------------------------------------------------------
// Agglomerates
// ---------------------------------------------------------------------------------------

/// A real contact history from (id, id, contact age at `now`) triples.
fn history_at(now: f64, contacts: &[(u64, u64, f64)]) -> ContactHistory {
    ContactHistory::restored(
        contacts.iter().map(|&(a, b, age)| {
            let onset_time = now - age;
            (pair_key(a, b), ContactRecord { onset_step: 0, onset_time, impact_speed: 0.01 })
        }),
        contacts.len() as u64,
    )
}

fn agglomerates_at(n: usize, now: f64, contacts: &[(u64, u64, f64)]) -> riser::analysis::Agglomerates {
    let history = history_at(now, contacts);
    agglomerates(n, bonded_contacts(&history, now, T_C_CRIT))
}

const LONG: f64 = 200e-6;

#[test]
fn doublets_triplets_and_chains() {
    let now = 1.5;
    // Two doublets among 10 particles.
    let a = agglomerates_at(10, now, &[(0, 1, LONG), (3, 2, LONG)]);
    assert_eq!(a.count, 2);
    assert_eq!(a.sizes.into_iter().collect::<Vec<_>>(), vec![(2, 2)]);
    assert_eq!(a.fraction_in_agglomerates, 0.4);
    assert_eq!(a.mean_size, 2.0);

    // A triplet chain 4–5–6 and a doublet 8–9: 5 of 20 particles, a = 5/2.
    let a = agglomerates_at(20, now, &[(4, 5, LONG), (6, 5, LONG), (9, 8, LONG)]);
    assert_eq!(a.count, 2);
    assert_eq!(a.sizes.iter().map(|(&s, &c)| (s, c)).collect::<Vec<_>>(), vec![(2, 1), (3, 1)]);
    assert_eq!(a.fraction_in_agglomerates, 0.25);
    assert_eq!(a.mean_size, 2.5);
    assert_eq!(a.members(), 5);

    // A closed triangle is one triplet, not double counted.
    let a = agglomerates_at(3, now, &[(0, 1, LONG), (1, 2, LONG), (0, 2, LONG)]);
    assert_eq!((a.count, a.fraction_in_agglomerates, a.mean_size), (1, 1.0, 3.0));

    // A chain of 7 built in scrambled order, plus two singlets.
    let a =
        agglomerates_at(9, now, &[(6, 5, LONG), (1, 2, LONG), (0, 1, LONG), (4, 3, LONG), (3, 2, LONG), (5, 4, LONG)]);
    assert_eq!(a.sizes.into_iter().collect::<Vec<_>>(), vec![(7, 1)]);
    assert_eq!(a.fraction_in_agglomerates, 7.0 / 9.0);

    // Nothing bonded.
    let a = agglomerates_at(5, now, &[]);
    assert_eq!((a.count, a.fraction_in_agglomerates, a.mean_size), (0, 0.0, 0.0));
    assert!(a.sizes.is_empty());
    let a = agglomerates(0, std::iter::empty());
    assert_eq!((a.count, a.fraction_in_agglomerates, a.mean_size), (0, 0.0, 0.0));
}

/// A chain across the periodic seam of x: particles 7 (at x = L − d/2), 2 (x = d/2) and
/// 11 (x = 3d/2) touch through the boundary. Union-find works on ids, so wrapping is
/// irrelevant; the history pairs are whatever the contact detection found.
#[test]
fn an_agglomerate_across_the_periodic_seam_is_one() {
    let l = 30.0 * D;
    let x: [(u64, f64); 3] = [(7, l - 0.5 * D), (2, 0.5 * D), (11, 1.5 * D)];
    let mut contacts = Vec::new();
    for w in x.windows(2) {
        let gap = (w[1].1 - w[0].1).rem_euclid(l);
        assert!((gap - D).abs() < 1e-12, "neighbours across the seam are one diameter apart");
        contacts.push((w[0].0, w[1].0, LONG));
    }
    let a = agglomerates_at(12, 2.0, &contacts);
    assert_eq!(a.sizes.into_iter().collect::<Vec<_>>(), vec![(3, 1)]);
    assert_eq!(a.fraction_in_agglomerates, 0.25);
}

#[test]
fn a_58_microsecond_contact_is_not_a_bond_and_60_is() {
    for now in [60e-6, 1.0, 3.999_97] {
        let history = history_at(now, &[(0, 1, 58e-6), (2, 3, 60e-6), (4, 5, 59e-6 - 1e-9)]);
        let bonds: Vec<_> = bonded_contacts(&history, now, T_C_CRIT).collect();
        assert_eq!(bonds, vec![(2, 3)], "at t = {now}");
    }
    // A particle touching a doublet for 58 µs is not a member yet.
    let a = agglomerates_at(6, 2.0, &[(0, 1, LONG), (1, 2, 58e-6)]);
    assert_eq!(a.sizes.into_iter().collect::<Vec<_>>(), vec![(2, 1)]);
    let a = agglomerates_at(6, 2.0, &[(0, 1, LONG), (1, 2, 60e-6)]);
    assert_eq!(a.sizes.into_iter().collect::<Vec<_>>(), vec![(3, 1)]);
}

/// Components by breadth-first search, as the reference.
fn component_sizes(n: usize, bonds: &[(u64, u64)]) -> Vec<usize> {
    let mut adjacent = vec![Vec::new(); n];
    for &(a, b) in bonds {
        adjacent[a as usize].push(b as usize);
        adjacent[b as usize].push(a as usize);
    }
    let mut seen = vec![false; n];
    let mut sizes = Vec::new();
    for start in 0..n {
        if seen[start] {
            continue;
        }
        let (mut queue, mut size) = (vec![start], 0);
        seen[start] = true;
        while let Some(i) = queue.pop() {
            size += 1;
            for &j in &adjacent[i] {
                if !seen[j] {
                    seen[j] = true;
                    queue.push(j);
                }
            }
        }
        if size >= 2 {
            sizes.push(size);
        }
    }
    sizes.sort_unstable();
    sizes
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// Union-find finds the same components as a graph search, whatever the order and
    /// orientation of the bonds, and A N = a × count.
    #[test]
    fn agglomerates_match_a_graph_search(
        n in 1usize..60, raw in prop::collection::vec((any::<u64>(), any::<u64>()), 0..80), seed in any::<u64>(),
    ) {
        let bonds: Vec<(u64, u64)> = raw.iter().map(|&(a, b)| (a % n as u64, b % n as u64)).collect();
        let a = agglomerates(n, bonds.iter().copied());
        let mut from_union_find: Vec<usize> =
            a.sizes.iter().flat_map(|(&size, &count)| std::iter::repeat(size).take(count)).collect();
        from_union_find.sort_unstable();
        prop_assert_eq!(&from_union_find, &component_sizes(n, &bonds));
        prop_assert_eq!(a.count, from_union_find.len());
        prop_assert!((a.fraction_in_agglomerates * n as f64 - a.mean_size * a.count as f64).abs() < 1e-9);

        // Shuffled and flipped.
        let mut rng = Rng::new(seed);
        let mut shuffled = bonds.clone();
        for i in (1..shuffled.len()).rev() {
            shuffled.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
        }
        let flipped = shuffled.iter().enumerate().map(|(i, &(x, y))| if i % 2 == 0 { (y, x) } else { (x, y) });
        prop_assert_eq!(agglomerates(n, flipped), a);
    }
}

// ---------------------------------------------------------------------------------------
// Granular temperature
// ---------------------------------------------------------------------------------------

#[test]
fn granular_temperature_of_a_known_distribution() {
    // Half at mean + s, half at mean − s along each axis: mean and T = s² exactly.
    let mean = [0.25, -1.5, 0.03];
    let spread = [0.1, 0.02, 0.5];
    let n = 1000;
    let v = |a: usize| -> Vec<f64> {
        (0..n).map(|i| mean[a] + if (i + a) % 2 == 0 { spread[a] } else { -spread[a] }).collect()
    };
    let (vx, vy, vz) = (v(0), v(1), v(2));
    let slots: Vec<u32> = (0..n as u32).collect();
    let m = velocity_moments(&vx, &vy, &vz, &slots);
    for a in 0..3 {
        assert!((m.mean[a] - mean[a]).abs() < 1e-14, "mean {a}: {}", m.mean[a]);
        assert!((m.temperature[a] / spread[a].powi(2) - 1.0).abs() < 1e-10, "T {a}: {}", m.temperature[a]);
    }

    // Gaussian velocities: the sample moments match within their errors,
    // sd(mean) = σ/√N and sd(T) = σ² √(2/N).
    let n = 200_000;
    let sigma = [0.01, 0.03, 0.02];
    let mut rng = Rng::new(42);
    let mut cols = [Vec::new(), Vec::new(), Vec::new()];
    for _ in 0..n {
        for a in 0..3 {
            cols[a].push(mean[a] + sigma[a] * rng.normal());
        }
    }
    let slots: Vec<u32> = (0..n as u32).collect();
    let m = velocity_moments(&cols[0], &cols[1], &cols[2], &slots);
    let n = n as f64;
    for a in 0..3 {
        assert!((m.mean[a] - mean[a]).abs() < 4.0 * sigma[a] / n.sqrt(), "mean {a}: {}", m.mean[a]);
        let t = sigma[a].powi(2);
        assert!((m.temperature[a] - t).abs() < 4.0 * t * (2.0 / n).sqrt(), "T {a}: {} vs {t}", m.temperature[a]);
    }
    assert_eq!(velocity_moments(&[], &[], &[], &[]), Default::default());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Reordering storage (as a neighbour rebuild does) and passing the slots in id
    /// order gives bitwise the same moments.
    #[test]
    fn velocity_moments_do_not_depend_on_storage_order(n in 1usize..300, seed in any::<u64>()) {
        let mut rng = Rng::new(seed);
        let mut p = Particles::with_capacity(n);
        for id in 0..n as u64 {
            let v = [0.3 + rng.normal(), -2.0 + 0.1 * rng.normal(), 1e-3 * rng.normal()];
            p.push(id, [0.0; 3], v, D / 2.0, 1e-9);
        }
        let identity: Vec<u32> = (0..n as u32).collect();
        let reference = velocity_moments(&p.vx, &p.vy, &p.vz, &identity);

        let mut order: Vec<u32> = identity.clone();
        for i in (1..n).rev() {
            order.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
        }
        let mut scratch = Vec::new();
        p.permute(&order, &mut scratch);
        let mut slots = vec![0u32; n];
        for (slot, &id) in p.id.iter().enumerate() {
            slots[id as usize] = slot as u32;
        }
        let moved = velocity_moments(&p.vx, &p.vy, &p.vz, &slots);
        for a in 0..3 {
            prop_assert_eq!(moved.mean[a].to_bits(), reference.mean[a].to_bits());
            prop_assert_eq!(moved.temperature[a].to_bits(), reference.temperature[a].to_bits());
        }
    }
}

// ---------------------------------------------------------------------------------------
// Impact histogram and Eq. 1
// ---------------------------------------------------------------------------------------

fn histogram_of(speeds: &[f64]) -> ImpactHistogram {
    let mut h = ImpactHistogram::new();
    for &v in speeds {
        h.add(v);
    }
    h
}

#[test]
fn default_binning_spans_a_hundredth_to_a_hundred_cm_per_s() {
    let h = ImpactHistogram::new();
    assert_eq!(h.bins(), 200);
    assert!((h.edge(0) - 1e-4).abs() < 1e-18 && (h.edge(200) - 1.0).abs() < 1e-14);
    assert!((h.edge(50) - 1e-3).abs() < 1e-17, "50 bins per decade");
    let mut h = histogram_of(&[0.0, -0.02, 5e-5, 1e-4, 0.5, 1.0, 3.0, f64::INFINITY, f64::NAN]);
    assert_eq!((h.underflow, h.overflow, h.invalid), (3, 3, 1));
    assert_eq!(h.count(), 8);
    assert_eq!(h.counts[0], 1, "the lower edge belongs to bin 0");
    assert!(h.merge(&ImpactHistogram::with_range(1e-4, 1.0, 100).unwrap()).is_err());
    assert!(ImpactHistogram::with_range(0.0, 1.0, 10).is_err());
    assert!(ImpactHistogram::with_range(1.0, 1.0, 10).is_err());
    assert!(ImpactHistogram::with_range(1e-3, 1.0, 0).is_err());
}

/// All impacts at known speeds away from the critical ones: 30 at 0.1 cm/s and 10 at
/// 0.5 cm/s (below v_a = 0.594 cm/s), 45 at 2 cm/s, 15 at 20 cm/s (above v_b = 8 cm/s):
/// ψ_a = 0.4, ψ_b = 0.15, ⟨A⟩ = 1/(1 + (4.66/π)(0.15/0.4)) = 0.642572...
#[test]
fn psi_and_eq_1_on_a_known_histogram() {
    let mut speeds = Vec::new();
    for (v, count) in [(1e-3, 30), (5e-3, 10), (2e-2, 45), (0.2, 15)] {
        speeds.extend(std::iter::repeat(v).take(count));
    }
    let h = histogram_of(&speeds);
    let model = psi_model(&h, V_A_CRIT, V_B_CRIT).unwrap();
    assert!((model.psi_a - 0.4).abs() < 1e-15, "ψ_a = {}", model.psi_a);
    assert!((model.psi_b - 0.15).abs() < 1e-15, "ψ_b = {}", model.psi_b);
    let expected = 1.0 / (1.0 + 4.66 / std::f64::consts::PI * 0.15 / 0.4);
    assert!((model.predicted_a - expected).abs() < 1e-15, "A = {} vs {expected}", model.predicted_a);
    assert!((expected - 0.642_572).abs() < 1e-6);
    assert!((S12_OVER_D2 / S11_OVER_D2 - 1.4833).abs() < 1e-4, "s12/s11 as in physics.md §10.3");

    // No slow impacts: nothing forms, A = 0 (also with no fast ones, where Eq. 1 is 0/0).
    let model = psi_model(&histogram_of(&[0.02, 0.3]), V_A_CRIT, V_B_CRIT).unwrap();
    assert_eq!((model.psi_a, model.predicted_a), (0.0, 0.0));
    assert_eq!(model.psi_b, 0.5);
    let model = psi_model(&histogram_of(&[0.02, 0.03]), V_A_CRIT, V_B_CRIT).unwrap();
    assert_eq!((model.psi_a, model.psi_b, model.predicted_a), (0.0, 0.0, 0.0));
    // No fast impacts: nothing breaks, A = 1.
    let model = psi_model(&histogram_of(&[1e-3, 0.02]), V_A_CRIT, V_B_CRIT).unwrap();
    assert_eq!((model.psi_a, model.psi_b, model.predicted_a), (0.5, 0.0, 1.0));
    // Underflow counts as slow, overflow as fast.
    let model = psi_model(&histogram_of(&[1e-6, 5.0]), V_A_CRIT, V_B_CRIT).unwrap();
    assert_eq!((model.psi_a, model.psi_b), (0.5, 0.5));

    assert_eq!(psi_model(&ImpactHistogram::new(), V_A_CRIT, V_B_CRIT), Err(AnalysisError::EmptyHistogram));
    assert!(psi_model(&h, 0.0, V_B_CRIT).is_err() && psi_model(&h, V_A_CRIT, f64::NAN).is_err());
}

/// Inside a bin the impacts are spread uniformly in log v: at the bin's geometric
/// midpoint half of them are below.
#[test]
fn fractions_interpolate_linearly_in_log_v_inside_a_bin() {
    let h0 = ImpactHistogram::new();
    let k = 120;
    let (lo, hi) = (h0.edge(k), h0.edge(k + 1));
    let inside = (lo * hi).sqrt() * 1.0001;
    let h = histogram_of(&[inside; 8]);
    assert_eq!(h.counts[k], 8);
    assert!((h.fraction_below((lo * hi).sqrt()) - 0.5).abs() < 1e-12);
    let quarter = lo * (hi / lo).powf(0.25);
    assert!((h.fraction_below(quarter) - 0.25).abs() < 1e-12);
    assert!((h.fraction_above(quarter) - 0.75).abs() < 1e-12);
    assert_eq!(h.fraction_below(lo), 0.0);
    assert_eq!(h.fraction_above(lo), 1.0);
    assert_eq!(h.fraction_below(hi), 1.0);
    assert_eq!(h.fraction_above(hi), 0.0);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// At every bin edge the fraction below is exactly the share of speeds below it, the
    /// two fractions add to one, and the fraction below never decreases.
    #[test]
    fn fractions_are_exact_at_edges_and_complementary(
        logs in prop::collection::vec(-4.5f64..0.5, 1..200), k in 0usize..=200, probes in prop::collection::vec(-5.0f64..1.0, 1..20),
    ) {
        let speeds: Vec<f64> = logs.iter().map(|l| 10f64.powf(*l)).collect();
        let h = histogram_of(&speeds);
        prop_assert_eq!(h.count(), speeds.len() as u64);
        let edge = h.edge(k);
        let below = speeds.iter().filter(|&&v| v < edge).count();
        prop_assert!((h.fraction_below(edge) - below as f64 / speeds.len() as f64).abs() < 1e-15);
        prop_assert!((h.fraction_above(edge) - (speeds.len() - below) as f64 / speeds.len() as f64).abs() < 1e-15);

        let mut probes: Vec<f64> = probes.iter().map(|l| 10f64.powf(*l)).collect();
        probes.sort_by(f64::total_cmp);
        let mut last = 0.0;
        for &v in &probes {
            let (b, a) = (h.fraction_below(v), h.fraction_above(v));
            prop_assert!((b + a - 1.0).abs() < 1e-12);
            prop_assert!(b >= last - 1e-15);
            last = b;
        }
    }

    /// Merging equals histogramming the concatenation.
    #[test]
    fn merge_is_concatenation(
        first in prop::collection::vec(-4.5f64..0.5, 0..100), second in prop::collection::vec(-4.5f64..0.5, 0..100),
    ) {
        let (a, b): (Vec<f64>, Vec<f64>) =
            (first.iter().map(|l| 10f64.powf(*l)).collect(), second.iter().map(|l| 10f64.powf(*l)).collect());
        let mut merged = histogram_of(&a);
        merged.merge(&histogram_of(&b)).unwrap();
        prop_assert_eq!(merged, histogram_of(&[a, b].concat()));
    }
}

// ---------------------------------------------------------------------------------------
// Block averages
// ---------------------------------------------------------------------------------------

#[test]
fn block_average_of_an_iid_series() {
    let (n, sigma, mu) = (100_000, 2.0, 5.0);
    let mut rng = Rng::new(9);
    let samples: Vec<f64> = (0..n).map(|_| mu + sigma * rng.normal()).collect();
    let (mean, se) = block_average(&samples, 50).unwrap();
    let expected_se = sigma / (n as f64).sqrt();
    assert!((mean - mu).abs() < 4.0 * expected_se, "mean {mean}");
    // The error estimate from 50 blocks has a relative spread 1/√(2 × 49) ≈ 0.10.
    assert!((se / expected_se - 1.0).abs() < 0.4, "se {se} vs σ/√n = {expected_se}");
}

/// An AR(1) series x_{t+1} = φ x_t + √(1−φ²) σ ξ has the same variance but a standard
/// error of the mean larger by √((1+φ)/(1−φ)); blocks much longer than 1/(1−φ) see it.
#[test]
fn block_average_sees_correlation() {
    let (n, phi) = (200_000, 0.9);
    let mut rng = Rng::new(3);
    let mut x = rng.normal();
    let samples: Vec<f64> = (0..n)
        .map(|_| {
            x = phi * x + (1.0f64 - phi * phi).sqrt() * rng.normal();
            x
        })
        .collect();
    let (mean, se) = block_average(&samples, 40).unwrap();
    let expected_se = ((1.0 + phi) / (1.0 - phi)).sqrt() / (n as f64).sqrt();
    assert!(mean.abs() < 4.0 * expected_se, "mean {mean}");
    assert!((se / expected_se - 1.0).abs() < 0.45, "se {se} vs {expected_se}");
}

#[test]
fn block_average_edge_cases() {
    assert_eq!(block_average(&[1.0, 2.0, 3.0], 1), None);
    assert_eq!(block_average(&[1.0, 2.0, 3.0], 4), None);
    assert_eq!(block_average(&[], 2), None);
    // 7 samples in 3 blocks of 2: the earliest sample is dropped.
    let (mean, se) = block_average(&[100.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0], 3).unwrap();
    assert_eq!(mean, 2.0);
    assert!((se - (1.0f64 / 3.0).sqrt()).abs() < 1e-15);
}

proptest! {
    /// A constant series has zero error; an affine map of a series maps its mean and
    /// scales its error.
    #[test]
    fn block_average_is_affine(
        samples in prop::collection::vec(-10.0f64..10.0, 4..200), blocks in 2usize..5, scale in 0.1f64..10.0, shift in -5.0f64..5.0,
    ) {
        let (mean, se) = block_average(&samples, blocks).unwrap();
        let mapped: Vec<f64> = samples.iter().map(|s| scale * s + shift).collect();
        let (m2, se2) = block_average(&mapped, blocks).unwrap();
        prop_assert!((m2 - (scale * mean + shift)).abs() < 1e-9);
        prop_assert!((se2 - scale * se).abs() < 1e-9);
        let (c, zero) = block_average(&vec![shift; samples.len()], blocks).unwrap();
        prop_assert!((c - shift).abs() < 1e-12 && zero < 1e-12);
    }
}

/// Eq. 1 from the tagged impacts takes ψ_a from the singlet–singlet histogram and ψ_b
/// from the singlet–doublet one.
#[test]
fn tagged_eq1_takes_each_psi_from_its_own_collisions() {
    let mut ss = ImpactHistogram::new();
    let mut sd = ImpactHistogram::new();
    for v in [0.001, 0.002, 0.003, 0.02] {
        ss.add(v);
    }
    for v in [0.1, 0.05] {
        sd.add(v);
    }
    let m = riser::analysis::psi_model_tagged(&ss, &sd, V_A_CRIT, V_B_CRIT).unwrap();
    assert!((m.psi_a - 0.75).abs() < 1e-12 && (m.psi_b - 0.5).abs() < 1e-12, "{m:?}");
    let expected = S11_OVER_D2 * 0.75 / (S11_OVER_D2 * 0.75 + S12_OVER_D2 * 0.5);
    assert!((m.predicted_a - expected).abs() < 1e-12);
    assert!(riser::analysis::psi_model_tagged(&ImpactHistogram::new(), &sd, V_A_CRIT, V_B_CRIT).is_err());
}
