//! Hock-Schittkowski test problems (W. Hock and K. Schittkowski, Test Examples for Nonlinear
//! Programming Codes, Lecture Notes in Economics and Mathematical Systems 187, Springer,
//! 1981), with their standard starting points and the optimal objective values of the
//! 1981 table (`f_star`), corrected where later work found better points: HS106
//! 7049.2480205 and HS116 97.5875096 (as the task states; the 1981 table lists 7049.330923
//! and 97.588409).
//!
//! Definitions follow the 1981 book (cross-checked against the AMPL/JuMP transcriptions of
//! the COPS/CUTE collections). Constraints are written as g_l <= g(x) <= g_u.

use super::ad::Ad;
use super::{AdProblem, INF};

const NINF: f64 = f64::NEG_INFINITY;

fn sq(a: Ad) -> Ad {
    a * a
}

fn free(n: usize) -> (Vec<f64>, Vec<f64>) {
    (vec![NINF; n], vec![INF; n])
}

/// `k` constraints g(x) >= 0.
fn ge0(k: usize) -> (Vec<f64>, Vec<f64>) {
    (vec![0.0; k], vec![INF; k])
}

/// `k` constraints g(x) = 0.
fn eq0(k: usize) -> (Vec<f64>, Vec<f64>) {
    (vec![0.0; k], vec![0.0; k])
}

fn problem(
    number: u32,
    x0: &[f64],
    bounds: (Vec<f64>, Vec<f64>),
    cons: (Vec<f64>, Vec<f64>),
    f: fn(&[Ad]) -> Ad,
    g: fn(&[Ad]) -> Vec<Ad>,
    f_star: f64,
) -> AdProblem {
    AdProblem::new(
        &format!("hs{number:03}"),
        x0.to_vec(),
        bounds.0,
        bounds.1,
        cons.0,
        cons.1,
        f,
        g,
        f_star,
    )
}

pub fn hs006() -> AdProblem {
    problem(
        6,
        &[-1.2, 1.0],
        free(2),
        eq0(1),
        |x| sq(1.0 - x[0]),
        |x| vec![10.0 * (x[1] - sq(x[0]))],
        0.0,
    )
}

pub fn hs007() -> AdProblem {
    problem(
        7,
        &[2.0, 2.0],
        free(2),
        eq0(1),
        |x| (1.0 + sq(x[0])).ln() - x[1],
        |x| vec![sq(1.0 + sq(x[0])) + sq(x[1]) - 4.0],
        -(3.0f64).sqrt(),
    )
}

pub fn hs010() -> AdProblem {
    problem(
        10,
        &[-10.0, 10.0],
        free(2),
        ge0(1),
        |x| x[0] - x[1],
        |x| vec![-3.0 * sq(x[0]) + 2.0 * x[0] * x[1] - sq(x[1]) + 1.0],
        -1.0,
    )
}

pub fn hs011() -> AdProblem {
    problem(
        11,
        &[4.9, 0.1],
        free(2),
        ge0(1),
        |x| sq(x[0] - 5.0) + sq(x[1]) - 25.0,
        |x| vec![-sq(x[0]) + x[1]],
        -8.498464223,
    )
}

pub fn hs012() -> AdProblem {
    problem(
        12,
        &[0.0, 0.0],
        free(2),
        ge0(1),
        |x| 0.5 * sq(x[0]) + sq(x[1]) - x[0] * x[1] - 7.0 * x[0] - 7.0 * x[1],
        |x| vec![25.0 - 4.0 * sq(x[0]) - sq(x[1])],
        -30.0,
    )
}

pub fn hs014() -> AdProblem {
    problem(
        14,
        &[2.0, 2.0],
        free(2),
        (vec![0.0, 0.0], vec![0.0, INF]),
        |x| sq(x[0] - 2.0) + sq(x[1] - 1.0),
        |x| vec![x[0] - 2.0 * x[1] + 1.0, -0.25 * sq(x[0]) - sq(x[1]) + 1.0],
        9.0 - 2.875 * (7.0f64).sqrt(),
    )
}

pub fn hs015() -> AdProblem {
    problem(
        15,
        &[-2.0, 1.0],
        (vec![NINF, NINF], vec![0.5, INF]),
        ge0(2),
        |x| 100.0 * sq(x[1] - sq(x[0])) + sq(1.0 - x[0]),
        |x| vec![x[0] * x[1] - 1.0, x[0] + sq(x[1])],
        306.5,
    )
}

pub fn hs018() -> AdProblem {
    problem(
        18,
        &[2.0, 2.0],
        (vec![2.0, 0.0], vec![50.0, 50.0]),
        ge0(2),
        |x| 0.01 * sq(x[0]) + sq(x[1]),
        |x| vec![x[0] * x[1] - 25.0, sq(x[0]) + sq(x[1]) - 25.0],
        5.0,
    )
}

pub fn hs021() -> AdProblem {
    problem(
        21,
        &[-1.0, -1.0],
        (vec![2.0, -50.0], vec![50.0, 50.0]),
        ge0(1),
        |x| 0.01 * sq(x[0]) + sq(x[1]) - 100.0,
        |x| vec![10.0 * x[0] - x[1] - 10.0],
        -99.96,
    )
}

pub fn hs022() -> AdProblem {
    problem(
        22,
        &[2.0, 2.0],
        free(2),
        ge0(2),
        |x| sq(x[0] - 2.0) + sq(x[1] - 1.0),
        |x| vec![-x[0] - x[1] + 2.0, -sq(x[0]) + x[1]],
        1.0,
    )
}

pub fn hs023() -> AdProblem {
    problem(
        23,
        &[3.0, 1.0],
        (vec![-50.0; 2], vec![50.0; 2]),
        ge0(5),
        |x| sq(x[0]) + sq(x[1]),
        |x| {
            vec![
                x[0] + x[1] - 1.0,
                sq(x[0]) + sq(x[1]) - 1.0,
                9.0 * sq(x[0]) + sq(x[1]) - 9.0,
                sq(x[0]) - x[1],
                sq(x[1]) - x[0],
            ]
        },
        2.0,
    )
}

pub fn hs027() -> AdProblem {
    problem(
        27,
        &[2.0, 2.0, 2.0],
        free(3),
        eq0(1),
        |x| 0.01 * sq(x[0] - 1.0) + sq(x[1] - sq(x[0])),
        |x| vec![x[0] + sq(x[2]) + 1.0],
        0.04,
    )
}

pub fn hs028() -> AdProblem {
    problem(
        28,
        &[-4.0, 1.0, 1.0],
        free(3),
        eq0(1),
        |x| sq(x[0] + x[1]) + sq(x[1] + x[2]),
        |x| vec![x[0] + 2.0 * x[1] + 3.0 * x[2] - 1.0],
        0.0,
    )
}

pub fn hs029() -> AdProblem {
    problem(
        29,
        &[1.0, 1.0, 1.0],
        free(3),
        ge0(1),
        |x| -(x[0] * x[1] * x[2]),
        |x| vec![-sq(x[0]) - 2.0 * sq(x[1]) - 4.0 * sq(x[2]) + 48.0],
        -16.0 * (2.0f64).sqrt(),
    )
}

pub fn hs030() -> AdProblem {
    problem(
        30,
        &[1.0, 1.0, 1.0],
        (vec![1.0, -10.0, -10.0], vec![10.0; 3]),
        ge0(1),
        |x| sq(x[0]) + sq(x[1]) + sq(x[2]),
        |x| vec![sq(x[0]) + sq(x[1]) - 1.0],
        1.0,
    )
}

pub fn hs031() -> AdProblem {
    problem(
        31,
        &[1.0, 1.0, 1.0],
        (vec![-10.0, 1.0, -10.0], vec![10.0, 10.0, 1.0]),
        ge0(1),
        |x| 9.0 * sq(x[0]) + sq(x[1]) + 9.0 * sq(x[2]),
        |x| vec![x[0] * x[1] - 1.0],
        6.0,
    )
}

pub fn hs032() -> AdProblem {
    problem(
        32,
        &[0.1, 0.7, 0.2],
        (vec![0.0; 3], vec![INF; 3]),
        (vec![0.0, 0.0], vec![INF, 0.0]),
        |x| sq(x[0] + 3.0 * x[1] + x[2]) + 4.0 * sq(x[0] - x[1]),
        |x| {
            vec![
                6.0 * x[1] + 4.0 * x[2] - x[0].powi(3) - 3.0,
                1.0 - x[0] - x[1] - x[2],
            ]
        },
        1.0,
    )
}

pub fn hs033() -> AdProblem {
    problem(
        33,
        &[0.0, 0.0, 3.0],
        (vec![0.0; 3], vec![INF, INF, 5.0]),
        ge0(2),
        |x| (x[0] - 1.0) * (x[0] - 2.0) * (x[0] - 3.0) + x[2],
        |x| {
            vec![
                sq(x[2]) - sq(x[0]) - sq(x[1]),
                sq(x[0]) + sq(x[1]) + sq(x[2]) - 4.0,
            ]
        },
        (2.0f64).sqrt() - 6.0,
    )
}

pub fn hs034() -> AdProblem {
    problem(
        34,
        &[0.0, 1.05, 2.9],
        (vec![0.0; 3], vec![100.0, 100.0, 10.0]),
        ge0(2),
        |x| -x[0],
        |x| vec![x[1] - x[0].exp(), x[2] - x[1].exp()],
        -(10.0f64).ln().ln(),
    )
}

pub fn hs035() -> AdProblem {
    problem(
        35,
        &[0.5, 0.5, 0.5],
        (vec![0.0; 3], vec![INF; 3]),
        ge0(1),
        |x| {
            9.0 - 8.0 * x[0] - 6.0 * x[1] - 4.0 * x[2]
                + 2.0 * sq(x[0])
                + 2.0 * sq(x[1])
                + sq(x[2])
                + 2.0 * x[0] * x[1]
                + 2.0 * x[0] * x[2]
        },
        |x| vec![3.0 - x[0] - x[1] - 2.0 * x[2]],
        1.0 / 9.0,
    )
}

pub fn hs036() -> AdProblem {
    problem(
        36,
        &[10.0, 10.0, 10.0],
        (vec![0.0; 3], vec![20.0, 11.0, 42.0]),
        ge0(1),
        |x| -(x[0] * x[1] * x[2]),
        |x| vec![72.0 - x[0] - 2.0 * x[1] - 2.0 * x[2]],
        -3300.0,
    )
}

pub fn hs037() -> AdProblem {
    problem(
        37,
        &[10.0, 10.0, 10.0],
        (vec![0.0; 3], vec![42.0; 3]),
        ge0(2),
        |x| -(x[0] * x[1] * x[2]),
        |x| {
            vec![
                72.0 - x[0] - 2.0 * x[1] - 2.0 * x[2],
                x[0] + 2.0 * x[1] + 2.0 * x[2],
            ]
        },
        -3456.0,
    )
}

pub fn hs039() -> AdProblem {
    problem(
        39,
        &[2.0; 4],
        free(4),
        eq0(2),
        |x| -x[0],
        |x| vec![x[1] - x[0].powi(3) - sq(x[2]), sq(x[0]) - x[1] - sq(x[3])],
        -1.0,
    )
}

pub fn hs040() -> AdProblem {
    problem(
        40,
        &[0.8; 4],
        free(4),
        eq0(3),
        |x| -(x[0] * x[1] * x[2] * x[3]),
        |x| {
            vec![
                x[0].powi(3) + sq(x[1]) - 1.0,
                sq(x[0]) * x[3] - x[2],
                sq(x[3]) - x[1],
            ]
        },
        -0.25,
    )
}

pub fn hs042() -> AdProblem {
    problem(
        42,
        &[1.0; 4],
        free(4),
        eq0(2),
        |x| sq(x[0] - 1.0) + sq(x[1] - 2.0) + sq(x[2] - 3.0) + sq(x[3] - 4.0),
        |x| vec![x[0] - 2.0, sq(x[2]) + sq(x[3]) - 2.0],
        28.0 - 10.0 * (2.0f64).sqrt(),
    )
}

pub fn hs043() -> AdProblem {
    problem(
        43,
        &[0.0; 4],
        free(4),
        ge0(3),
        |x| {
            sq(x[0]) + sq(x[1]) + 2.0 * sq(x[2]) + sq(x[3]) - 5.0 * x[0] - 5.0 * x[1] - 21.0 * x[2]
                + 7.0 * x[3]
        },
        |x| {
            vec![
                8.0 - sq(x[0]) - sq(x[1]) - sq(x[2]) - sq(x[3]) - x[0] + x[1] - x[2] + x[3],
                10.0 - sq(x[0]) - 2.0 * sq(x[1]) - sq(x[2]) - 2.0 * sq(x[3]) + x[0] + x[3],
                5.0 - 2.0 * sq(x[0]) - sq(x[1]) - sq(x[2]) - 2.0 * x[0] + x[1] + x[3],
            ]
        },
        -44.0,
    )
}

pub fn hs044() -> AdProblem {
    problem(
        44,
        &[0.0; 4],
        (vec![0.0; 4], vec![INF; 4]),
        ge0(6),
        |x| x[0] - x[1] - x[2] - x[0] * x[2] + x[0] * x[3] + x[1] * x[2] - x[1] * x[3],
        |x| {
            vec![
                8.0 - x[0] - 2.0 * x[1],
                12.0 - 4.0 * x[0] - x[1],
                12.0 - 3.0 * x[0] - 4.0 * x[1],
                8.0 - 2.0 * x[2] - x[3],
                8.0 - x[2] - 2.0 * x[3],
                5.0 - x[2] - x[3],
            ]
        },
        -15.0,
    )
}

pub fn hs048() -> AdProblem {
    problem(
        48,
        &[3.0, 5.0, -3.0, 2.0, -2.0],
        free(5),
        eq0(2),
        |x| sq(x[0] - 1.0) + sq(x[1] - x[2]) + sq(x[3] - x[4]),
        |x| {
            vec![
                x[0] + x[1] + x[2] + x[3] + x[4] - 5.0,
                x[2] - 2.0 * (x[3] + x[4]) + 3.0,
            ]
        },
        0.0,
    )
}

pub fn hs051() -> AdProblem {
    problem(
        51,
        &[2.5, 0.5, 2.0, -1.0, 0.5],
        free(5),
        eq0(3),
        |x| sq(x[0] - x[1]) + sq(x[1] + x[2] - 2.0) + sq(x[3] - 1.0) + sq(x[4] - 1.0),
        |x| {
            vec![
                x[0] + 3.0 * x[1] - 4.0,
                x[2] + x[3] - 2.0 * x[4],
                x[1] - x[4],
            ]
        },
        0.0,
    )
}

fn hs052_constraints(x: &[Ad]) -> Vec<Ad> {
    vec![x[0] + 3.0 * x[1], x[2] + x[3] - 2.0 * x[4], x[1] - x[4]]
}

pub fn hs052() -> AdProblem {
    problem(
        52,
        &[2.0; 5],
        free(5),
        eq0(3),
        |x| sq(4.0 * x[0] - x[1]) + sq(x[1] + x[2] - 2.0) + sq(x[3] - 1.0) + sq(x[4] - 1.0),
        hs052_constraints,
        1859.0 / 349.0,
    )
}

pub fn hs053() -> AdProblem {
    problem(
        53,
        &[2.0; 5],
        (vec![-10.0; 5], vec![10.0; 5]),
        eq0(3),
        |x| sq(x[0] - x[1]) + sq(x[1] + x[2] - 2.0) + sq(x[3] - 1.0) + sq(x[4] - 1.0),
        hs052_constraints,
        176.0 / 43.0,
    )
}

pub fn hs060() -> AdProblem {
    problem(
        60,
        &[2.0; 3],
        (vec![-10.0; 3], vec![10.0; 3]),
        eq0(1),
        |x| sq(x[0] - 1.0) + sq(x[0] - x[1]) + (x[1] - x[2]).powi(4),
        |x| vec![x[0] * (1.0 + sq(x[1])) + x[2].powi(4) - 4.0 - 3.0 * (2.0f64).sqrt()],
        0.0325682002,
    )
}

pub fn hs061() -> AdProblem {
    problem(
        61,
        &[0.0; 3],
        free(3),
        eq0(2),
        |x| {
            4.0 * sq(x[0]) + 2.0 * sq(x[1]) + 2.0 * sq(x[2]) - 33.0 * x[0] + 16.0 * x[1]
                - 24.0 * x[2]
        },
        |x| {
            vec![
                3.0 * x[0] - 2.0 * sq(x[1]) - 7.0,
                4.0 * x[0] - sq(x[2]) - 11.0,
            ]
        },
        -143.6461422,
    )
}

pub fn hs063() -> AdProblem {
    problem(
        63,
        &[2.0; 3],
        (vec![0.0; 3], vec![INF; 3]),
        eq0(2),
        |x| 1000.0 - sq(x[0]) - 2.0 * sq(x[1]) - sq(x[2]) - x[0] * x[1] - x[0] * x[2],
        |x| {
            vec![
                8.0 * x[0] + 14.0 * x[1] + 7.0 * x[2] - 56.0,
                sq(x[0]) + sq(x[1]) + sq(x[2]) - 25.0,
            ]
        },
        961.7151721,
    )
}

pub fn hs064() -> AdProblem {
    problem(
        64,
        &[1.0; 3],
        (vec![1e-5; 3], vec![INF; 3]),
        ge0(1),
        |x| {
            5.0 * x[0]
                + 50000.0 / x[0]
                + 20.0 * x[1]
                + 72000.0 / x[1]
                + 10.0 * x[2]
                + 144000.0 / x[2]
        },
        |x| vec![1.0 - 4.0 / x[0] - 32.0 / x[1] - 120.0 / x[2]],
        6299.842428,
    )
}

pub fn hs065() -> AdProblem {
    problem(
        65,
        &[-5.0, 5.0, 0.0],
        (vec![-4.5, -4.5, -5.0], vec![4.5, 4.5, 5.0]),
        ge0(1),
        |x| sq(x[0] - x[1]) + sq(x[0] + x[1] - 10.0) / 9.0 + sq(x[2] - 5.0),
        |x| vec![48.0 - sq(x[0]) - sq(x[1]) - sq(x[2])],
        0.9535288567,
    )
}

pub fn hs066() -> AdProblem {
    problem(
        66,
        &[0.0, 1.05, 2.9],
        (vec![0.0; 3], vec![100.0, 100.0, 10.0]),
        ge0(2),
        |x| 0.2 * x[2] - 0.8 * x[0],
        |x| vec![x[1] - x[0].exp(), x[2] - x[1].exp()],
        0.5181632741,
    )
}

pub fn hs071() -> AdProblem {
    problem(
        71,
        &[1.0, 5.0, 5.0, 1.0],
        (vec![1.0; 4], vec![5.0; 4]),
        (vec![25.0, 40.0], vec![INF, 40.0]),
        |x| x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2],
        |x| {
            vec![
                x[0] * x[1] * x[2] * x[3],
                sq(x[0]) + sq(x[1]) + sq(x[2]) + sq(x[3]),
            ]
        },
        17.0140173,
    )
}

pub fn hs076() -> AdProblem {
    problem(
        76,
        &[0.5; 4],
        (vec![0.0; 4], vec![INF; 4]),
        ge0(3),
        |x| {
            sq(x[0]) + 0.5 * sq(x[1]) + sq(x[2]) + 0.5 * sq(x[3]) - x[0] * x[2] + x[2] * x[3]
                - x[0]
                - 3.0 * x[1]
                + x[2]
                - x[3]
        },
        |x| {
            vec![
                5.0 - x[0] - 2.0 * x[1] - x[2] - x[3],
                4.0 - 3.0 * x[0] - x[1] - 2.0 * x[2] + x[3],
                x[1] + 4.0 * x[2] - 1.5,
            ]
        },
        -4.681818181,
    )
}

pub fn hs077() -> AdProblem {
    problem(
        77,
        &[2.0; 5],
        free(5),
        eq0(2),
        |x| {
            sq(x[0] - 1.0)
                + sq(x[0] - x[1])
                + sq(x[2] - 1.0)
                + (x[3] - 1.0).powi(4)
                + (x[4] - 1.0).powi(6)
        },
        |x| {
            vec![
                sq(x[0]) * x[3] + (x[3] - x[4]).sin() - 2.0 * (2.0f64).sqrt(),
                x[1] + x[2].powi(4) * sq(x[3]) - 8.0 - (2.0f64).sqrt(),
            ]
        },
        0.24150513,
    )
}

fn hs078_80_constraints(x: &[Ad]) -> Vec<Ad> {
    vec![
        sq(x[0]) + sq(x[1]) + sq(x[2]) + sq(x[3]) + sq(x[4]) - 10.0,
        x[1] * x[2] - 5.0 * x[3] * x[4],
        x[0].powi(3) + x[1].powi(3) + 1.0,
    ]
}

pub fn hs078() -> AdProblem {
    problem(
        78,
        &[-2.0, 1.5, 2.0, -1.0, -1.0],
        free(5),
        eq0(3),
        |x| x[0] * x[1] * x[2] * x[3] * x[4],
        hs078_80_constraints,
        -2.91970041,
    )
}

pub fn hs079() -> AdProblem {
    problem(
        79,
        &[2.0; 5],
        free(5),
        eq0(3),
        |x| {
            sq(x[0] - 1.0)
                + sq(x[0] - x[1])
                + sq(x[1] - x[2])
                + (x[2] - x[3]).powi(4)
                + (x[3] - x[4]).powi(4)
        },
        |x| {
            vec![
                x[0] + sq(x[1]) + x[2].powi(3) - 2.0 - 3.0 * (2.0f64).sqrt(),
                x[1] - sq(x[2]) + x[3] + 2.0 - 2.0 * (2.0f64).sqrt(),
                x[0] * x[4] - 2.0,
            ]
        },
        0.0787768209,
    )
}

fn hs080_bounds() -> (Vec<f64>, Vec<f64>) {
    (
        vec![-2.3, -2.3, -3.2, -3.2, -3.2],
        vec![2.3, 2.3, 3.2, 3.2, 3.2],
    )
}

pub fn hs080() -> AdProblem {
    problem(
        80,
        &[-2.0, 2.0, 2.0, -1.0, -1.0],
        hs080_bounds(),
        eq0(3),
        |x| (x[0] * x[1] * x[2] * x[3] * x[4]).exp(),
        hs078_80_constraints,
        0.0539498478,
    )
}

pub fn hs081() -> AdProblem {
    problem(
        81,
        &[-2.0, 2.0, 2.0, -1.0, -1.0],
        hs080_bounds(),
        eq0(3),
        |x| (x[0] * x[1] * x[2] * x[3] * x[4]).exp() - 0.5 * sq(x[0].powi(3) + x[1].powi(3) + 1.0),
        hs078_80_constraints,
        0.0539498478,
    )
}

pub fn hs093() -> AdProblem {
    problem(
        93,
        &[5.54, 4.4, 12.02, 11.82, 0.702, 0.852],
        (vec![0.0; 6], vec![INF; 6]),
        ge0(2),
        |x| {
            let a = x[0] + x[1] + x[2];
            let b = x[0] + 1.57 * x[1] + x[3];
            0.0204 * x[0] * x[3] * a
                + 0.0187 * x[1] * x[2] * b
                + 0.0607 * x[0] * x[3] * sq(x[4]) * a
                + 0.0437 * x[1] * x[2] * sq(x[5]) * b
        },
        |x| {
            let a = x[0] + x[1] + x[2];
            let b = x[0] + 1.57 * x[1] + x[3];
            vec![
                0.001 * x[0] * x[1] * x[2] * x[3] * x[4] * x[5] - 2.07,
                1.0 - 0.00062 * x[0] * x[3] * sq(x[4]) * a - 0.00058 * x[1] * x[2] * sq(x[5]) * b,
            ]
        },
        135.075961,
    )
}

pub fn hs100() -> AdProblem {
    problem(
        100,
        &[1.0, 2.0, 0.0, 4.0, 0.0, 1.0, 1.0],
        free(7),
        ge0(4),
        |x| {
            sq(x[0] - 10.0)
                + 5.0 * sq(x[1] - 12.0)
                + x[2].powi(4)
                + 3.0 * sq(x[3] - 11.0)
                + 10.0 * x[4].powi(6)
                + 7.0 * sq(x[5])
                + x[6].powi(4)
                - 4.0 * x[5] * x[6]
                - 10.0 * x[5]
                - 8.0 * x[6]
        },
        |x| {
            vec![
                127.0 - 2.0 * sq(x[0]) - 3.0 * x[1].powi(4) - x[2] - 4.0 * sq(x[3]) - 5.0 * x[4],
                282.0 - 7.0 * x[0] - 3.0 * x[1] - 10.0 * sq(x[2]) - x[3] + x[4],
                196.0 - 23.0 * x[0] - sq(x[1]) - 6.0 * sq(x[5]) + 8.0 * x[6],
                -4.0 * sq(x[0]) - sq(x[1]) + 3.0 * x[0] * x[1] - 2.0 * sq(x[2]) - 5.0 * x[5]
                    + 11.0 * x[6],
            ]
        },
        680.6300573,
    )
}

pub fn hs104() -> AdProblem {
    fn objective(x: &[Ad]) -> Ad {
        0.4 * (x[0] / x[6]).powf(0.67) + 0.4 * (x[1] / x[7]).powf(0.67) + 10.0 - x[0] - x[1]
    }
    problem(
        104,
        &[6.0, 3.0, 0.4, 0.2, 6.0, 6.0, 1.0, 0.5],
        (vec![0.1; 8], vec![10.0; 8]),
        (vec![0.0, 0.0, 0.0, 0.0, 1.0], vec![INF, INF, INF, INF, 4.2]),
        objective,
        |x| {
            vec![
                1.0 - 0.0588 * x[4] * x[6] - 0.1 * x[0],
                1.0 - 0.0588 * x[5] * x[7] - 0.1 * x[0] - 0.1 * x[1],
                1.0 - 4.0 * x[2] / x[4]
                    - 2.0 * x[2].powf(-0.71) / x[4]
                    - 0.0588 * x[2].powf(-1.3) * x[6],
                1.0 - 4.0 * x[3] / x[5]
                    - 2.0 * x[3].powf(-0.71) / x[5]
                    - 0.0588 * x[3].powf(-1.3) * x[7],
                objective(x),
            ]
        },
        3.9511634396,
    )
}

pub fn hs106() -> AdProblem {
    problem(
        106,
        &[5000.0, 5000.0, 5000.0, 200.0, 350.0, 150.0, 225.0, 425.0],
        (
            vec![100.0, 1000.0, 1000.0, 10.0, 10.0, 10.0, 10.0, 10.0],
            vec![
                10000.0, 10000.0, 10000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0,
            ],
        ),
        ge0(6),
        |x| x[0] + x[1] + x[2],
        |x| {
            vec![
                1.0 - 0.0025 * (x[3] + x[5]),
                1.0 - 0.0025 * (x[4] + x[6] - x[3]),
                1.0 - 0.01 * (x[7] - x[4]),
                x[0] * x[5] - 833.33252 * x[3] - 100.0 * x[0] + 83333.333,
                x[1] * x[6] - 1250.0 * x[4] - x[1] * x[3] + 1250.0 * x[3],
                x[2] * x[7] - 1250000.0 - x[2] * x[4] + 2500.0 * x[4],
            ]
        },
        7049.2480205,
    )
}

pub fn hs108() -> AdProblem {
    let mut lower = vec![NINF; 9];
    lower[8] = 0.0;
    problem(
        108,
        &[1.0; 9],
        (lower, vec![INF; 9]),
        ge0(13),
        |x| {
            -0.5 * (x[0] * x[3] - x[1] * x[2] + x[2] * x[8] - x[4] * x[8] + x[4] * x[7]
                - x[5] * x[6])
        },
        |x| {
            vec![
                1.0 - sq(x[2]) - sq(x[3]),
                1.0 - sq(x[8]),
                1.0 - sq(x[4]) - sq(x[5]),
                1.0 - sq(x[0]) - sq(x[1] - x[8]),
                1.0 - sq(x[0] - x[4]) - sq(x[1] - x[5]),
                1.0 - sq(x[0] - x[6]) - sq(x[1] - x[7]),
                1.0 - sq(x[2] - x[4]) - sq(x[3] - x[5]),
                1.0 - sq(x[2] - x[6]) - sq(x[3] - x[7]),
                1.0 - sq(x[6]) - sq(x[7] - x[8]),
                x[0] * x[3] - x[1] * x[2],
                x[2] * x[8],
                -x[4] * x[8],
                x[4] * x[7] - x[5] * x[6],
            ]
        },
        -0.8660254038,
    )
}

pub fn hs113() -> AdProblem {
    problem(
        113,
        &[2.0, 3.0, 5.0, 5.0, 1.0, 2.0, 7.0, 3.0, 6.0, 10.0],
        free(10),
        ge0(8),
        |x| {
            sq(x[0]) + sq(x[1]) + x[0] * x[1] - 14.0 * x[0] - 16.0 * x[1]
                + sq(x[2] - 10.0)
                + 4.0 * sq(x[3] - 5.0)
                + sq(x[4] - 3.0)
                + 2.0 * sq(x[5] - 1.0)
                + 5.0 * sq(x[6])
                + 7.0 * sq(x[7] - 11.0)
                + 2.0 * sq(x[8] - 10.0)
                + sq(x[9] - 7.0)
                + 45.0
        },
        |x| {
            vec![
                105.0 - 4.0 * x[0] - 5.0 * x[1] + 3.0 * x[6] - 9.0 * x[7],
                -10.0 * x[0] + 8.0 * x[1] + 17.0 * x[6] - 2.0 * x[7],
                8.0 * x[0] - 2.0 * x[1] - 5.0 * x[8] + 2.0 * x[9] + 12.0,
                -3.0 * sq(x[0] - 2.0) - 4.0 * sq(x[1] - 3.0) - 2.0 * sq(x[2]) + 7.0 * x[3] + 120.0,
                -5.0 * sq(x[0]) - 8.0 * x[1] - sq(x[2] - 6.0) + 2.0 * x[3] + 40.0,
                -0.5 * sq(x[0] - 8.0) - 2.0 * sq(x[1] - 4.0) - 3.0 * sq(x[4]) + x[5] + 30.0,
                -sq(x[0]) - 2.0 * sq(x[1] - 2.0) + 2.0 * x[0] * x[1] - 14.0 * x[4] + 6.0 * x[5],
                3.0 * x[0] - 6.0 * x[1] - 12.0 * sq(x[8] - 8.0) + 7.0 * x[9],
            ]
        },
        24.3062091,
    )
}

pub fn hs116() -> AdProblem {
    const A: f64 = 0.002;
    const B: f64 = 1.262626;
    const C: f64 = 1.231059;
    const D: f64 = 0.03475;
    const E: f64 = 0.975;
    const F: f64 = 0.00975;
    // Row 3 is the two-sided 50 <= x11 + x12 + x13 <= 250.
    let mut lower = vec![0.0; 14];
    let mut upper = vec![INF; 14];
    lower[3] = 50.0;
    upper[3] = 250.0;
    problem(
        116,
        &[
            0.5, 0.8, 0.9, 0.1, 0.14, 0.5, 489.0, 80.0, 650.0, 450.0, 150.0, 150.0, 150.0,
        ],
        (
            vec![
                0.1, 0.1, 0.1, 0.0001, 0.1, 0.1, 0.1, 0.1, 500.0, 0.1, 1.0, 0.0001, 0.0001,
            ],
            vec![
                1.0, 1.0, 1.0, 0.1, 0.9, 0.9, 1000.0, 1000.0, 1000.0, 500.0, 150.0, 150.0, 150.0,
            ],
        ),
        (lower, upper),
        |x| x[10] + x[11] + x[12],
        |x| {
            vec![
                x[2] - x[1],
                x[1] - x[0],
                1.0 - A * x[6] + A * x[7],
                x[10] + x[11] + x[12],
                x[12] - B * x[9] + C * x[2] * x[9],
                x[4] - D * x[1] - E * x[1] * x[4] + F * sq(x[1]),
                x[5] - D * x[2] - E * x[2] * x[5] + F * sq(x[2]),
                x[3] - D * x[0] - E * x[0] * x[3] + F * sq(x[0]),
                x[11] - B * x[8] + C * x[1] * x[8],
                x[10] - B * x[7] + C * x[0] * x[7],
                x[4] * x[6] - x[0] * x[7] - x[3] * x[6] + x[3] * x[7],
                1.0 - A * (x[1] * x[8] + x[4] * x[7] - x[0] * x[7] - x[5] * x[8]) - x[4] - x[5],
                x[1] * x[8] - x[2] * x[9] - x[5] * x[8] - 500.0 * x[1] + 500.0 * x[5] + x[1] * x[9],
                x[1] - 0.9 - A * (x[1] * x[9] - x[2] * x[9]),
            ]
        },
        97.5875096,
    )
}

/// HS118 as in the 1981 book: demands 60, 50, 70, 85, 100 and ramp limits
/// -7 <= x_{3j+1} - x_{3j-2} <= 6, -7 <= x_{3j+2} - x_{3j-1} <= 7, -7 <= x_{3j+3} - x_{3j} <= 6.
/// (The JuMP transcription in OptimizationProblems.jl orders demands and limits differently;
/// this convex QP has a unique optimum, 664.8204500 only with the book's data.)
pub fn hs118() -> AdProblem {
    let mut lower = vec![8.0, 43.0, 3.0];
    let mut upper = vec![21.0, 57.0, 16.0];
    for _ in 0..4 {
        lower.extend([0.0, 0.0, 0.0]);
        upper.extend([90.0, 120.0, 60.0]);
    }
    let mut g_lower = Vec::new();
    let mut g_upper = Vec::new();
    for _ in 0..4 {
        g_lower.extend([-7.0, -7.0, -7.0]);
        g_upper.extend([6.0, 7.0, 6.0]);
    }
    g_lower.extend([60.0, 50.0, 70.0, 85.0, 100.0]);
    g_upper.extend([INF; 5]);
    problem(
        118,
        &[
            20.0, 55.0, 15.0, 20.0, 60.0, 20.0, 20.0, 60.0, 20.0, 20.0, 60.0, 20.0, 20.0, 60.0,
            20.0,
        ],
        (lower, upper),
        (g_lower, g_upper),
        |x| {
            let mut f = Ad::constant(0.0);
            for k in 0..5 {
                f = f
                    + 2.3 * x[3 * k]
                    + 0.0001 * sq(x[3 * k])
                    + 1.7 * x[3 * k + 1]
                    + 0.0001 * sq(x[3 * k + 1])
                    + 2.2 * x[3 * k + 2]
                    + 0.00015 * sq(x[3 * k + 2]);
            }
            f
        },
        |x| {
            let mut g = Vec::new();
            for j in 1..5 {
                g.push(x[3 * j] - x[3 * j - 3]);
                g.push(x[3 * j + 1] - x[3 * j - 2]);
                g.push(x[3 * j + 2] - x[3 * j - 1]);
            }
            g.push(x[0] + x[1] + x[2]);
            g.push(x[3] + x[4] + x[5]);
            g.push(x[6] + x[7] + x[8]);
            g.push(x[9] + x[10] + x[11]);
            g.push(x[12] + x[13] + x[14]);
            g
        },
        664.8204500,
    )
}

/// Every problem of the collection, in order.
pub fn all() -> Vec<AdProblem> {
    vec![
        hs006(),
        hs007(),
        hs010(),
        hs011(),
        hs012(),
        hs014(),
        hs015(),
        hs018(),
        hs021(),
        hs022(),
        hs023(),
        hs027(),
        hs028(),
        hs029(),
        hs030(),
        hs031(),
        hs032(),
        hs033(),
        hs034(),
        hs035(),
        hs036(),
        hs037(),
        hs039(),
        hs040(),
        hs042(),
        hs043(),
        hs044(),
        hs048(),
        hs051(),
        hs052(),
        hs053(),
        hs060(),
        hs061(),
        hs063(),
        hs064(),
        hs065(),
        hs066(),
        hs071(),
        hs076(),
        hs077(),
        hs078(),
        hs079(),
        hs080(),
        hs081(),
        hs093(),
        hs100(),
        hs104(),
        hs106(),
        hs108(),
        hs113(),
        hs116(),
        hs118(),
    ]
}
