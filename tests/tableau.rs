//! The Dormand–Prince 5(4) tableau itself: consistency and the order
//! conditions (Hairer, Nørsett & Wanner I, Table II.2.2: the 17 rooted-tree
//! conditions up to order 5). A single wrong digit in any coefficient fails
//! one of these.

use snake_core::integrate::tableau::{A, B, B_HAT, C, DENSE, E, STAGES};

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// A·v.
fn a_times(v: &[f64]) -> Vec<f64> {
    (0..STAGES).map(|i| dot(&A[i], v)).collect()
}

fn hadamard(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x * y).collect()
}

/// The order conditions up to `order` for weights `w`: (name, value, exact).
fn order_conditions(w: &[f64], order: usize) -> Vec<(&'static str, f64, f64)> {
    let c = C.to_vec();
    let ones = vec![1.0; STAGES];
    let c2 = hadamard(&c, &c);
    let c3 = hadamard(&c2, &c);
    let c4 = hadamard(&c3, &c);
    let ac = a_times(&c);
    let ac2 = a_times(&c2);
    let ac3 = a_times(&c3);
    let aac = a_times(&ac);
    let aac2 = a_times(&ac2);
    let aaac = a_times(&aac);
    let a_cac = a_times(&hadamard(&c, &ac));
    let mut conds = vec![("b·1", dot(w, &ones), 1.0)];
    if order >= 2 {
        conds.push(("b·c", dot(w, &c), 1.0 / 2.0));
    }
    if order >= 3 {
        conds.push(("b·c²", dot(w, &c2), 1.0 / 3.0));
        conds.push(("b·Ac", dot(w, &ac), 1.0 / 6.0));
    }
    if order >= 4 {
        conds.push(("b·c³", dot(w, &c3), 1.0 / 4.0));
        conds.push(("b·(c∘Ac)", dot(w, &hadamard(&c, &ac)), 1.0 / 8.0));
        conds.push(("b·Ac²", dot(w, &ac2), 1.0 / 12.0));
        conds.push(("b·AAc", dot(w, &aac), 1.0 / 24.0));
    }
    if order >= 5 {
        conds.push(("b·c⁴", dot(w, &c4), 1.0 / 5.0));
        conds.push(("b·(c²∘Ac)", dot(w, &hadamard(&c2, &ac)), 1.0 / 10.0));
        conds.push(("b·(c∘Ac²)", dot(w, &hadamard(&c, &ac2)), 1.0 / 15.0));
        conds.push(("b·(c∘AAc)", dot(w, &hadamard(&c, &aac)), 1.0 / 30.0));
        conds.push(("b·(Ac)²", dot(w, &hadamard(&ac, &ac)), 1.0 / 20.0));
        conds.push(("b·Ac³", dot(w, &ac3), 1.0 / 20.0));
        conds.push(("b·A(c∘Ac)", dot(w, &a_cac), 1.0 / 40.0));
        conds.push(("b·AAc²", dot(w, &aac2), 1.0 / 60.0));
        conds.push(("b·AAAc", dot(w, &aaac), 1.0 / 120.0));
    }
    conds
}

#[test]
fn nodes_are_row_sums() {
    for i in 0..STAGES {
        let row_sum: f64 = A[i].iter().sum();
        assert!(
            (row_sum - C[i]).abs() < 1e-14,
            "c_{} = {} but Σ_j a_ij = {}",
            i + 1,
            C[i],
            row_sum
        );
    }
}

#[test]
fn explicit_and_fsal() {
    for (i, row) in A.iter().enumerate() {
        for (j, &a) in row.iter().enumerate() {
            if j >= i {
                assert_eq!(
                    a,
                    0.0,
                    "a_{}{} must be zero in an explicit method",
                    i + 1,
                    j + 1
                );
            }
        }
    }
    // First same as last: the last stage is evaluated at the new solution.
    assert_eq!(A[STAGES - 1], B, "row 7 of A must equal b (FSAL)");
    assert_eq!(C[STAGES - 1], 1.0);
}

#[test]
fn fifth_order_weights_satisfy_all_17_conditions() {
    let conds = order_conditions(&B, 5);
    assert_eq!(conds.len(), 17);
    for (name, value, exact) in conds {
        assert!(
            (value - exact).abs() < 1e-14,
            "order condition {name}: {value} ≠ {exact}"
        );
    }
}

#[test]
fn embedded_weights_are_fourth_order_not_fifth() {
    let conds = order_conditions(&B_HAT, 4);
    assert_eq!(conds.len(), 8);
    for (name, value, exact) in conds {
        assert!(
            (value - exact).abs() < 1e-14,
            "embedded order condition {name}: {value} ≠ {exact}"
        );
    }
    // If b̂ also met every fifth-order condition the error estimate would
    // vanish: at least one must fail clearly.
    let worst = order_conditions(&B_HAT, 5)
        .into_iter()
        .map(|(_, v, e)| (v - e).abs())
        .fold(0.0, f64::max);
    assert!(worst > 1e-6, "b̂ should be of order 4 only");
}

#[test]
fn error_weights_are_b_minus_b_hat() {
    for i in 0..STAGES {
        assert!(
            (E[i] - (B[i] - B_HAT[i])).abs() < 1e-16,
            "e_{} = {} but b − b̂ = {}",
            i + 1,
            E[i],
            B[i] - B_HAT[i]
        );
    }
}

/// The continuous extension y(θ) = y0 + h Σ b_i(θ) k_i must reproduce b at
/// θ = 1 and satisfy the order-4 conditions Σ b_i(θ) c_i^(q−1) = θ^q / q for
/// q = 1…4 at every θ (quadrature conditions of the dense output; Hairer
/// II.6). The weights are rebuilt here from Hairer's representation.
#[test]
fn dense_output_weights_have_order_four() {
    // y(θ) = r1 + θ(r2 + (1−θ)(r3 + θ(r4 + (1−θ) r5))), with
    // r2 = h Σ b k, r3 = h k1 − r2, r4 = r2 − h k7 − r3, r5 = h Σ d k.
    let weights = |theta: f64| -> Vec<f64> {
        let t1 = 1.0 - theta;
        (0..STAGES)
            .map(|i| {
                let r2 = B[i];
                let k1 = if i == 0 { 1.0 } else { 0.0 };
                let k7 = if i == STAGES - 1 { 1.0 } else { 0.0 };
                let r3 = k1 - r2;
                let r4 = r2 - k7 - r3;
                let r5 = DENSE[i];
                theta * (r2 + t1 * (r3 + theta * (r4 + t1 * r5)))
            })
            .collect()
    };
    let at_one = weights(1.0);
    for i in 0..STAGES {
        assert!((at_one[i] - B[i]).abs() < 1e-15);
    }
    for &theta in &[0.1, 0.25, 0.5, 0.8, 0.95] {
        let w = weights(theta);
        let ones = vec![1.0; STAGES];
        let c = C.to_vec();
        let c2 = hadamard(&c, &c);
        let c3 = hadamard(&c2, &c);
        let conds = [
            (dot(&w, &ones), theta),
            (dot(&w, &c), theta.powi(2) / 2.0),
            (dot(&w, &c2), theta.powi(3) / 3.0),
            (dot(&w, &a_times(&c)), theta.powi(3) / 6.0),
            (dot(&w, &c3), theta.powi(4) / 4.0),
            (dot(&w, &hadamard(&c, &a_times(&c))), theta.powi(4) / 8.0),
            (dot(&w, &a_times(&c2)), theta.powi(4) / 12.0),
            (dot(&w, &a_times(&a_times(&c))), theta.powi(4) / 24.0),
        ];
        for (k, (v, exact)) in conds.iter().enumerate() {
            assert!(
                (v - exact).abs() < 1e-13,
                "dense condition {k} at θ = {theta}: {v} ≠ {exact}"
            );
        }
    }
}
