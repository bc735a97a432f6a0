//! The run-time form of the sparse-forward Jacobian plan (`jacobian.rs` builds it): the values,
//! local partials, coefficients and tangent positions of one evaluation as one program of
//! [`Step`]s, scheduled by level and run in dispatches of one to four steps of one kind.
//!
//! Why: an interpreter that dispatches on every step pays a few cycles per step for the
//! indirect jump and the decoding, whatever the step computes (on the Delta III plan about
//! 5 cycles per step, even when no step depends on another). Two steps per dispatch cost about
//! a third less per step; a loop over a run of steps of varying length costs more than it
//! saves (its exit is mispredicted about once per run). So every step writes its own buffer
//! entries once (single assignment) and can be moved freely as long as it follows the steps
//! whose entries it reads: the schedule puts every step at its level (one more than the
//! deepest step it reads from) and sorts each level by kind; a run of one kind at one level is
//! cut into codes of 4, 3, 2 or 1 steps, each straight-line code. Steps of one level are
//! independent, which also gives the processor independent work to overlap with the value
//! chain's square roots, divisions and `exp`.
//!
//! The operands of all codes are one stream of `u32` words read in order (one base pointer,
//! no per-kind lists to keep in registers), and the loops index the buffers without bounds
//! checks: `schedule` bounds every index once and `run` checks the buffers' lengths once per
//! call (the only `unsafe` code of the crate; each access carries a debug assertion).
//!
//! The program knows nothing of elimination or coefficients: it runs what it is given. Values
//! and partials are computed by the operations' own definitions (`Op::local`, and
//! `eval_instr` for the rest); the other steps are products, sums and dot products over the
//! partials buffer, which also holds the coefficients and the compact tangents.

use super::data::Tape;
use super::eval::EvalError;
use super::op::{Op, FIRST_ORDER};
use std::collections::HashMap;

/// One step. Slots index the values; every other index is into the partials buffer (local
/// partials, then coefficients, then tangents).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Step {
    /// Value and partials (from `d` on) of a frequent pure operation, arguments inline.
    Mul {
        out: u32,
        a: u32,
        b: u32,
        d: u32,
    },
    MulAdd {
        out: u32,
        a: u32,
        b: u32,
        c: u32,
        d: u32,
    },
    MulSub {
        out: u32,
        a: u32,
        b: u32,
        c: u32,
        d: u32,
    },
    Add {
        out: u32,
        a: u32,
        b: u32,
        d: u32,
    },
    Sub {
        out: u32,
        a: u32,
        b: u32,
        d: u32,
    },
    Div {
        out: u32,
        a: u32,
        b: u32,
        d: u32,
    },
    Neg {
        out: u32,
        a: u32,
        d: u32,
    },
    Sqrt {
        out: u32,
        a: u32,
        d: u32,
    },
    Exp {
        out: u32,
        a: u32,
        d: u32,
    },
    Sin {
        out: u32,
        a: u32,
        d: u32,
    },
    Cos {
        out: u32,
        a: u32,
        d: u32,
    },
    /// `powi[2]` and `powi[3]`.
    Square {
        out: u32,
        a: u32,
        d: u32,
    },
    Cube {
        out: u32,
        a: u32,
        d: u32,
    },
    Select {
        out: u32,
        a: u32,
        b: u32,
        c: u32,
        d: u32,
    },
    /// Value and partials of any other instruction (its index in the tape).
    Other {
        instr: u32,
    },
    /// `d[dst] = d[a] * d[b] * scale`, 0 if either factor is 0.
    CoefMul {
        dst: u32,
        a: u32,
        b: u32,
        scale: f64,
    },
    /// `d[dst] = d[a] * scale`, 0 if `d[a]` is 0.
    CoefScale {
        dst: u32,
        a: u32,
        scale: f64,
    },
    /// `d[dst] = d[a] + d[b]`.
    CoefAdd {
        dst: u32,
        a: u32,
        b: u32,
    },
    /// A tangent position: `d[dst] = 0 + sum of term(d[c], d[t])` over one, two, three or more
    /// terms (coefficient, tangent), in that order; `TanN`'s terms are `terms[start..end]` of
    /// the list given with the steps.
    Tan1 {
        dst: u32,
        c: u32,
        t: u32,
    },
    Tan2 {
        dst: u32,
        c1: u32,
        t1: u32,
        c2: u32,
        t2: u32,
    },
    Tan3 {
        dst: u32,
        c: [u32; 3],
        t: [u32; 3],
    },
    TanN {
        dst: u32,
        start: u32,
        end: u32,
    },
}

/// The buffer an index refers to: the slots' values, or the partials buffer (local
/// partials, coefficients and tangents).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Buffer {
    Values,
    Partials,
}

/// The kinds of step, in the order a level runs them (values first: within a level no step
/// reads another, so any order would do).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Mul,
    MulAdd,
    MulSub,
    Add,
    Sub,
    Div,
    Neg,
    Sqrt,
    Exp,
    Sin,
    Cos,
    Square,
    Cube,
    Select,
    Other,
    CoefMul,
    CoefMulScaled,
    CoefScale,
    CoefAdd,
    Tan1,
    Tan2,
    Tan3,
    TanN,
}

impl Step {
    /// Whether this step computes an instruction's value (and partials).
    pub(crate) fn is_value(&self) -> bool {
        self.kind() <= Kind::Other
    }

    fn kind(&self) -> Kind {
        match self {
            Step::Mul { .. } => Kind::Mul,
            Step::MulAdd { .. } => Kind::MulAdd,
            Step::MulSub { .. } => Kind::MulSub,
            Step::Add { .. } => Kind::Add,
            Step::Sub { .. } => Kind::Sub,
            Step::Div { .. } => Kind::Div,
            Step::Neg { .. } => Kind::Neg,
            Step::Sqrt { .. } => Kind::Sqrt,
            Step::Exp { .. } => Kind::Exp,
            Step::Sin { .. } => Kind::Sin,
            Step::Cos { .. } => Kind::Cos,
            Step::Square { .. } => Kind::Square,
            Step::Select { .. } => Kind::Select,
            Step::Cube { .. } => Kind::Cube,
            Step::Other { .. } => Kind::Other,
            Step::CoefMul { scale: 1.0, .. } => Kind::CoefMul,
            Step::CoefMul { .. } => Kind::CoefMulScaled,
            Step::CoefScale { .. } => Kind::CoefScale,
            Step::CoefAdd { .. } => Kind::CoefAdd,
            Step::Tan1 { .. } => Kind::Tan1,
            Step::Tan2 { .. } => Kind::Tan2,
            Step::Tan3 { .. } => Kind::Tan3,
            Step::TanN { .. } => Kind::TanN,
        }
    }

    /// The entries this step reads and writes, as (buffer, index).
    fn accesses(&self, tape: &Tape, terms: &[(u32, u32)]) -> (Vec<Entry>, Vec<Entry>) {
        use Buffer::*;
        let value = |args: &[u32], out: u32, d: u32, n: u32| {
            let reads = args.iter().map(|&a| (Values, a)).collect();
            let mut writes = vec![(Values, out)];
            writes.extend((d..d + n).map(|k| (Partials, k)));
            (reads, writes)
        };
        match *self {
            Step::Mul { out, a, b, d }
            | Step::Add { out, a, b, d }
            | Step::Sub { out, a, b, d }
            | Step::Div { out, a, b, d } => value(&[a, b], out, d, 2),
            Step::MulAdd { out, a, b, c, d }
            | Step::MulSub { out, a, b, c, d }
            | Step::Select { out, a, b, c, d } => value(&[a, b, c], out, d, 3),
            Step::Neg { out, a, d }
            | Step::Sqrt { out, a, d }
            | Step::Exp { out, a, d }
            | Step::Sin { out, a, d }
            | Step::Cos { out, a, d }
            | Step::Square { out, a, d }
            | Step::Cube { out, a, d } => value(&[a], out, d, 1),
            Step::Other { instr } => {
                let instr = &tape.instrs[instr as usize];
                let args = tape.args_of(instr);
                value(args, instr.out, instr.d_offset, args.len() as u32)
            }
            Step::CoefMul { dst, a, b, .. } | Step::CoefAdd { dst, a, b } => {
                (vec![(Partials, a), (Partials, b)], vec![(Partials, dst)])
            }
            Step::CoefScale { dst, a, .. } => (vec![(Partials, a)], vec![(Partials, dst)]),
            Step::Tan1 { dst, c, t } => (vec![(Partials, c), (Partials, t)], vec![(Partials, dst)]),
            Step::Tan2 {
                dst,
                c1,
                t1,
                c2,
                t2,
            } => (
                vec![
                    (Partials, c1),
                    (Partials, t1),
                    (Partials, c2),
                    (Partials, t2),
                ],
                vec![(Partials, dst)],
            ),
            Step::Tan3 { dst, c, t } => (
                (0..3)
                    .flat_map(|j| [(Partials, c[j]), (Partials, t[j])])
                    .collect(),
                vec![(Partials, dst)],
            ),
            Step::TanN { dst, start, end } => {
                let mut reads = Vec::new();
                for &(c, t) in &terms[start as usize..end as usize] {
                    reads.push((Partials, c));
                    reads.push((Partials, t));
                }
                (reads, vec![(Partials, dst)])
            }
        }
    }
}

/// A buffer entry: (buffer, index).
type Entry = (Buffer, u32);

/// Buffer lengths the program needs: every index its steps use is below these.
#[derive(Clone, Copy, Debug, Default)]
struct Bounds {
    values: usize,
    partials: usize,
}

/// A run of steps of one kind at one level, `start..end` of the schedule.
#[derive(Clone, Copy, Debug)]
struct Batch {
    kind: Kind,
    start: usize,
    end: usize,
}

/// What the executor dispatches on: one kind of step and how many of them (1 to 4) run
/// together. Every code is straight-line code: a loop with a varying trip count would
/// mispredict its exit about once per batch, which costs more than the dispatches saved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Code {
    Mul1,
    Mul2,
    Mul3,
    Mul4,
    MulAdd1,
    MulAdd2,
    MulAdd3,
    MulAdd4,
    MulSub1,
    MulSub2,
    MulSub3,
    MulSub4,
    Add1,
    Add2,
    Add3,
    Add4,
    Sub1,
    Sub2,
    Sub3,
    Sub4,
    Div1,
    Div2,
    Div3,
    Div4,
    Neg1,
    Neg2,
    Neg3,
    Neg4,
    Sqrt1,
    Sqrt2,
    Sqrt3,
    Sqrt4,
    Exp1,
    Exp2,
    Exp3,
    Exp4,
    Sin1,
    Sin2,
    Sin3,
    Sin4,
    Cos1,
    Cos2,
    Cos3,
    Cos4,
    Square1,
    Square2,
    Square3,
    Square4,
    Cube1,
    Cube2,
    Cube3,
    Cube4,
    Select1,
    Select2,
    Select3,
    Select4,
    Other,
    CoefMul1,
    CoefMul2,
    CoefMul3,
    CoefMul4,
    CoefMulScaled1,
    CoefMulScaled2,
    CoefMulScaled3,
    CoefMulScaled4,
    CoefScale1,
    CoefScale2,
    CoefScale3,
    CoefScale4,
    CoefAdd1,
    CoefAdd2,
    CoefAdd3,
    CoefAdd4,
    Tan1x1,
    Tan1x2,
    Tan1x3,
    Tan1x4,
    Tan2x1,
    Tan2x2,
    Tan2x3,
    Tan2x4,
    Tan3x1,
    Tan3x2,
    Tan3x3,
    Tan3x4,
    TanN,
}

impl Code {
    /// The code running `width` (1 to 4) steps of `kind` (`Other` and `TanN`: one).
    fn of(kind: Kind, width: usize) -> Code {
        use Code::*;
        let four = |codes: [Code; 4]| codes[width - 1];
        match kind {
            Kind::Mul => four([Mul1, Mul2, Mul3, Mul4]),
            Kind::MulAdd => four([MulAdd1, MulAdd2, MulAdd3, MulAdd4]),
            Kind::MulSub => four([MulSub1, MulSub2, MulSub3, MulSub4]),
            Kind::Add => four([Add1, Add2, Add3, Add4]),
            Kind::Sub => four([Sub1, Sub2, Sub3, Sub4]),
            Kind::Div => four([Div1, Div2, Div3, Div4]),
            Kind::Neg => four([Neg1, Neg2, Neg3, Neg4]),
            Kind::Sqrt => four([Sqrt1, Sqrt2, Sqrt3, Sqrt4]),
            Kind::Exp => four([Exp1, Exp2, Exp3, Exp4]),
            Kind::Sin => four([Sin1, Sin2, Sin3, Sin4]),
            Kind::Cos => four([Cos1, Cos2, Cos3, Cos4]),
            Kind::Square => four([Square1, Square2, Square3, Square4]),
            Kind::Cube => four([Cube1, Cube2, Cube3, Cube4]),
            Kind::Select => four([Select1, Select2, Select3, Select4]),
            Kind::Other => Other,
            Kind::CoefMul => four([CoefMul1, CoefMul2, CoefMul3, CoefMul4]),
            Kind::CoefMulScaled => four([
                CoefMulScaled1,
                CoefMulScaled2,
                CoefMulScaled3,
                CoefMulScaled4,
            ]),
            Kind::CoefScale => four([CoefScale1, CoefScale2, CoefScale3, CoefScale4]),
            Kind::CoefAdd => four([CoefAdd1, CoefAdd2, CoefAdd3, CoefAdd4]),
            Kind::Tan1 => four([Tan1x1, Tan1x2, Tan1x3, Tan1x4]),
            Kind::Tan2 => four([Tan2x1, Tan2x2, Tan2x3, Tan2x4]),
            Kind::Tan3 => four([Tan3x1, Tan3x2, Tan3x3, Tan3x4]),
            Kind::TanN => TanN,
        }
    }
}

/// The scheduled program: one code per dispatch, and the operands of all of them in one
/// stream, in order (each code reads a known number of words, except `TanN`, whose second
/// word is its number of terms).
#[derive(Clone, Debug, Default)]
pub(crate) struct Program {
    codes: Vec<Code>,
    operands: Vec<u32>,
    bounds: Bounds,
    n_steps: usize,
}

/// A term of a tangent dot product: a zero coefficient contributes 0 whatever the tangent
/// (which may be NaN below an untaken branch).
#[inline(always)]
pub(crate) fn term(c: f64, t: f64) -> f64 {
    let product = c * t;
    // Branch-free: the pattern of zero coefficients varies from call to call.
    if c != 0.0 {
        product
    } else {
        0.0
    }
}

/// `buf[i]` without a bounds check.
///
/// # Safety
/// `i < buf.len()`.
#[inline(always)]
unsafe fn read(buf: &[f64], i: u32) -> f64 {
    debug_assert!((i as usize) < buf.len());
    // SAFETY: the caller guarantees `i < buf.len()`.
    unsafe { *buf.get_unchecked(i as usize) }
}

/// `buf[i] = v` without a bounds check.
///
/// # Safety
/// `i < buf.len()`.
#[inline(always)]
unsafe fn write(buf: &mut [f64], i: u32, v: f64) {
    debug_assert!((i as usize) < buf.len());
    // SAFETY: the caller guarantees `i < buf.len()`.
    unsafe { *buf.get_unchecked_mut(i as usize) = v }
}

/// The `W` operand words from `at`.
///
/// # Safety
/// `at + W <= ops.len()`.
#[inline(always)]
unsafe fn words<const W: usize>(ops: &[u32], at: usize) -> [u32; W] {
    debug_assert!(at + W <= ops.len());
    // SAFETY: the caller guarantees the `W` words are in `ops`; `[u32; W]` has the layout
    // of `W` consecutive `u32`, and any alignment of `u32` is one of `[u32; W]`.
    unsafe { *(ops.as_ptr().add(at) as *const [u32; W]) }
}

/// The buffers one run works on.
struct Buffers<'a> {
    values: &'a mut [f64],
    d: &'a mut [f64],
}

impl Buffers<'_> {
    /// `N` pure operations `op` with `A` arguments: operands `[out, args.., d]` each.
    ///
    /// # Safety
    /// The operands are in `ops` and their slots and partials in the buffers.
    #[inline(always)]
    unsafe fn pure<const ORDER: u8, const N: usize, const A: usize, const W: usize>(
        &mut self,
        op: Op,
        ops: &[u32],
        at: &mut usize,
    ) {
        for _ in 0..N {
            // SAFETY: as the caller guarantees.
            unsafe {
                let w: [u32; W] = words(ops, *at);
                let mut x = [0.0; 3];
                for j in 0..A {
                    x[j] = read(self.values, w[1 + j]);
                }
                let mut partials = [0.0; 3];
                let mut second = [0.0; 6];
                let value = op.local::<ORDER>(&x, &mut partials, &mut second);
                write(self.values, w[0], value);
                for (j, &p) in partials[..A].iter().enumerate() {
                    // Unit partials (`add`, `sub`, `neg`, the `c` of `a * b + c`) are folded
                    // into the plan, nothing reads them (`op` is a constant: no branch).
                    if ORDER >= FIRST_ORDER && op.unit_partial(j).is_none() {
                        write(self.d, w[W - 1] + j as u32, p);
                    }
                }
            }
            *at += W;
        }
    }

    /// `N` coefficient products `[dst, a, b]` (scaled: `[dst, a, b, scale bits low, high]`).
    ///
    /// # Safety
    /// The operands are in `ops` and their indices in `d`.
    #[inline(always)]
    unsafe fn coef_mul<const N: usize, const SCALED: bool>(&mut self, ops: &[u32], at: &mut usize) {
        for _ in 0..N {
            // SAFETY: as the caller guarantees.
            unsafe {
                let [dst, a, b] = words::<3>(ops, *at);
                let (x, y) = (read(self.d, a), read(self.d, b));
                let mut product = x * y;
                if SCALED {
                    product *= scale(ops, *at + 3);
                    *at += 2;
                }
                // Branch-free "0 if either is 0": the zeros vary per call.
                write(
                    self.d,
                    dst,
                    if x == 0.0 || y == 0.0 { 0.0 } else { product },
                );
            }
            *at += 3;
        }
    }

    /// `N` coefficient scalings `[dst, a, scale bits low, high]`.
    ///
    /// # Safety
    /// The operands are in `ops` and their indices in `d`.
    #[inline(always)]
    unsafe fn coef_scale<const N: usize>(&mut self, ops: &[u32], at: &mut usize) {
        for _ in 0..N {
            // SAFETY: as the caller guarantees.
            unsafe {
                let [dst, a] = words::<2>(ops, *at);
                let x = read(self.d, a);
                let product = x * scale(ops, *at + 2);
                write(self.d, dst, if x == 0.0 { 0.0 } else { product });
            }
            *at += 4;
        }
    }

    /// `N` coefficient sums `[dst, a, b]`.
    ///
    /// # Safety
    /// The operands are in `ops` and their indices in `d`.
    #[inline(always)]
    unsafe fn coef_add<const N: usize>(&mut self, ops: &[u32], at: &mut usize) {
        for _ in 0..N {
            // SAFETY: as the caller guarantees.
            unsafe {
                let [dst, a, b] = words::<3>(ops, *at);
                write(self.d, dst, read(self.d, a) + read(self.d, b));
            }
            *at += 3;
        }
    }

    /// `N` tangent positions of `T` terms each: `[dst, c1, t1, .., cT, tT]`.
    ///
    /// # Safety
    /// The operands are in `ops`, their coefficients in `d` and positions in `tan`.
    #[inline(always)]
    unsafe fn tangent<const N: usize, const T: usize, const W: usize>(
        &mut self,
        ops: &[u32],
        at: &mut usize,
    ) {
        for _ in 0..N {
            // SAFETY: as the caller guarantees.
            unsafe {
                let w: [u32; W] = words(ops, *at);
                // The sum in term order from 0, as every mode sums.
                let mut acc = 0.0;
                for j in 0..T {
                    acc += term(read(self.d, w[1 + 2 * j]), read(self.d, w[2 + 2 * j]));
                }
                write(self.d, w[0], acc);
            }
            *at += W;
        }
    }
}

/// The scale stored in two operand words from `at` (low half first).
///
/// # Safety
/// `at + 2 <= ops.len()`.
#[inline(always)]
unsafe fn scale(ops: &[u32], at: usize) -> f64 {
    // SAFETY: as the caller guarantees.
    let [low, high] = unsafe { words::<2>(ops, at) };
    f64::from_bits(low as u64 | (high as u64) << 32)
}

/// The two operand words holding `v` (low half first).
fn scale_words(v: f64) -> [u32; 2] {
    let bits = v.to_bits();
    [bits as u32, (bits >> 32) as u32]
}

impl Program {
    /// Schedules `steps` (given in an order where every step follows those it reads from;
    /// `TanN` terms in `terms`) by level and kind.
    pub(crate) fn schedule(tape: &Tape, steps: &[Step], terms: &[(u32, u32)]) -> Program {
        let mut program = Program {
            n_steps: steps.len(),
            ..Program::default()
        };
        // Levels: entries nobody writes (inputs, constants, seeds) are at level 0.
        let mut level_of: HashMap<Entry, u32> = HashMap::new();
        let mut order: Vec<(u32, Kind, usize)> = Vec::with_capacity(steps.len());
        for (k, step) in steps.iter().enumerate() {
            let (reads, writes) = step.accesses(tape, terms);
            let level = 1 + reads
                .iter()
                .map(|r| level_of.get(r).copied().unwrap_or(0))
                .max()
                .unwrap_or(0);
            for &(buffer, index) in reads.iter().chain(&writes) {
                let bound = index as usize + 1;
                let b = &mut program.bounds;
                match buffer {
                    Buffer::Values => b.values = b.values.max(bound),
                    Buffer::Partials => b.partials = b.partials.max(bound),
                }
            }
            for w in writes {
                level_of.insert(w, level);
            }
            order.push((level, step.kind(), k));
        }
        order.sort_unstable();
        let mut batches: Vec<Batch> = Vec::new();
        for (i, &(level, kind, _)) in order.iter().enumerate() {
            match batches.last_mut() {
                Some(batch) if batch.kind == kind && order[batch.start].0 == level => {
                    batch.end += 1
                }
                _ => batches.push(Batch {
                    kind,
                    start: i,
                    end: i + 1,
                }),
            }
        }
        for batch in batches {
            let max_width = match batch.kind {
                Kind::Other | Kind::TanN => 1,
                _ => 4,
            };
            let mut start = batch.start;
            while start < batch.end {
                // 4, then what is left (5 = 4 + 1, 6 = 4 + 2, 7 = 4 + 3).
                let width = (batch.end - start).min(max_width);
                program.codes.push(Code::of(batch.kind, width));
                for &(_, _, k) in &order[start..start + width] {
                    program.push_operands(steps[k], terms);
                }
                start += width;
            }
        }
        program
    }

    /// Appends the operand words of one step.
    fn push_operands(&mut self, step: Step, terms: &[(u32, u32)]) {
        let ops = &mut self.operands;
        match step {
            Step::Mul { out, a, b, d }
            | Step::Add { out, a, b, d }
            | Step::Sub { out, a, b, d }
            | Step::Div { out, a, b, d } => ops.extend([out, a, b, d]),
            Step::MulAdd { out, a, b, c, d }
            | Step::MulSub { out, a, b, c, d }
            | Step::Select { out, a, b, c, d } => ops.extend([out, a, b, c, d]),
            Step::Neg { out, a, d }
            | Step::Sqrt { out, a, d }
            | Step::Exp { out, a, d }
            | Step::Sin { out, a, d }
            | Step::Cos { out, a, d }
            | Step::Square { out, a, d }
            | Step::Cube { out, a, d } => ops.extend([out, a, d]),
            Step::Other { instr } => ops.push(instr),
            Step::CoefMul {
                dst,
                a,
                b,
                scale: 1.0,
            } => ops.extend([dst, a, b]),
            Step::CoefMul { dst, a, b, scale } => {
                ops.extend([dst, a, b]);
                ops.extend(scale_words(scale));
            }
            Step::CoefScale { dst, a, scale } => {
                ops.extend([dst, a]);
                ops.extend(scale_words(scale));
            }
            Step::CoefAdd { dst, a, b } => ops.extend([dst, a, b]),
            Step::Tan1 { dst, c, t } => ops.extend([dst, c, t]),
            Step::Tan2 {
                dst,
                c1,
                t1,
                c2,
                t2,
            } => ops.extend([dst, c1, t1, c2, t2]),
            Step::Tan3 { dst, c, t } => ops.extend([dst, c[0], t[0], c[1], t[1], c[2], t[2]]),
            Step::TanN { dst, start, end } => {
                ops.extend([dst, end - start]);
                for &(c, t) in &terms[start as usize..end as usize] {
                    ops.extend([c, t]);
                }
            }
        }
    }

    /// (steps, dispatches per run).
    pub(crate) fn size(&self) -> (usize, usize) {
        (self.n_steps, self.codes.len())
    }

    /// Runs the program: values and (to `ORDER`: a program of value steps only can run
    /// without partials) local partials of every instruction into `values` and `d`,
    /// coefficients and tangents into `d` after the partials. The inputs and constants must
    /// be in `values` already.
    pub(crate) fn run<const ORDER: u8>(
        &self,
        tape: &Tape,
        values: &mut [f64],
        d: &mut [f64],
        dd: &mut [f64],
        scratch: &mut [f64],
    ) -> Result<(), EvalError> {
        // Once per call instead of once per access: the loop below indexes without checks.
        let bounds = &self.bounds;
        assert!(
            values.len() >= bounds.values && d.len() >= bounds.partials,
            "workspace buffers shorter than the program's"
        );
        let mut b = Buffers { values, d };
        let ops = &self.operands[..];
        let mut at = 0;
        for &code in &self.codes {
            use Code::*;
            // SAFETY: `schedule` wrote, for every code, exactly the operand words the code
            // reads, in order, so `at` stays within `ops`; it computed, from these very steps
            // (never changed after), an exclusive bound of every index each buffer is accessed
            // at (the `Other` instructions index with checks), and the assertion above makes
            // every buffer at least that long.
            unsafe {
                match code {
                    Mul1 => b.pure::<ORDER, 1, 2, 4>(Op::Mul, ops, &mut at),
                    Mul2 => b.pure::<ORDER, 2, 2, 4>(Op::Mul, ops, &mut at),
                    Mul3 => b.pure::<ORDER, 3, 2, 4>(Op::Mul, ops, &mut at),
                    Mul4 => b.pure::<ORDER, 4, 2, 4>(Op::Mul, ops, &mut at),
                    MulAdd1 => b.pure::<ORDER, 1, 3, 5>(Op::MulAdd, ops, &mut at),
                    MulAdd2 => b.pure::<ORDER, 2, 3, 5>(Op::MulAdd, ops, &mut at),
                    MulAdd3 => b.pure::<ORDER, 3, 3, 5>(Op::MulAdd, ops, &mut at),
                    MulAdd4 => b.pure::<ORDER, 4, 3, 5>(Op::MulAdd, ops, &mut at),
                    MulSub1 => b.pure::<ORDER, 1, 3, 5>(Op::MulSub, ops, &mut at),
                    MulSub2 => b.pure::<ORDER, 2, 3, 5>(Op::MulSub, ops, &mut at),
                    MulSub3 => b.pure::<ORDER, 3, 3, 5>(Op::MulSub, ops, &mut at),
                    MulSub4 => b.pure::<ORDER, 4, 3, 5>(Op::MulSub, ops, &mut at),
                    Add1 => b.pure::<ORDER, 1, 2, 4>(Op::Add, ops, &mut at),
                    Add2 => b.pure::<ORDER, 2, 2, 4>(Op::Add, ops, &mut at),
                    Add3 => b.pure::<ORDER, 3, 2, 4>(Op::Add, ops, &mut at),
                    Add4 => b.pure::<ORDER, 4, 2, 4>(Op::Add, ops, &mut at),
                    Sub1 => b.pure::<ORDER, 1, 2, 4>(Op::Sub, ops, &mut at),
                    Sub2 => b.pure::<ORDER, 2, 2, 4>(Op::Sub, ops, &mut at),
                    Sub3 => b.pure::<ORDER, 3, 2, 4>(Op::Sub, ops, &mut at),
                    Sub4 => b.pure::<ORDER, 4, 2, 4>(Op::Sub, ops, &mut at),
                    Div1 => b.pure::<ORDER, 1, 2, 4>(Op::Div, ops, &mut at),
                    Div2 => b.pure::<ORDER, 2, 2, 4>(Op::Div, ops, &mut at),
                    Div3 => b.pure::<ORDER, 3, 2, 4>(Op::Div, ops, &mut at),
                    Div4 => b.pure::<ORDER, 4, 2, 4>(Op::Div, ops, &mut at),
                    Neg1 => b.pure::<ORDER, 1, 1, 3>(Op::Neg, ops, &mut at),
                    Neg2 => b.pure::<ORDER, 2, 1, 3>(Op::Neg, ops, &mut at),
                    Neg3 => b.pure::<ORDER, 3, 1, 3>(Op::Neg, ops, &mut at),
                    Neg4 => b.pure::<ORDER, 4, 1, 3>(Op::Neg, ops, &mut at),
                    Sqrt1 => b.pure::<ORDER, 1, 1, 3>(Op::Sqrt, ops, &mut at),
                    Sqrt2 => b.pure::<ORDER, 2, 1, 3>(Op::Sqrt, ops, &mut at),
                    Sqrt3 => b.pure::<ORDER, 3, 1, 3>(Op::Sqrt, ops, &mut at),
                    Sqrt4 => b.pure::<ORDER, 4, 1, 3>(Op::Sqrt, ops, &mut at),
                    Exp1 => b.pure::<ORDER, 1, 1, 3>(Op::Exp, ops, &mut at),
                    Exp2 => b.pure::<ORDER, 2, 1, 3>(Op::Exp, ops, &mut at),
                    Exp3 => b.pure::<ORDER, 3, 1, 3>(Op::Exp, ops, &mut at),
                    Exp4 => b.pure::<ORDER, 4, 1, 3>(Op::Exp, ops, &mut at),
                    Sin1 => b.pure::<ORDER, 1, 1, 3>(Op::Sin, ops, &mut at),
                    Sin2 => b.pure::<ORDER, 2, 1, 3>(Op::Sin, ops, &mut at),
                    Sin3 => b.pure::<ORDER, 3, 1, 3>(Op::Sin, ops, &mut at),
                    Sin4 => b.pure::<ORDER, 4, 1, 3>(Op::Sin, ops, &mut at),
                    Cos1 => b.pure::<ORDER, 1, 1, 3>(Op::Cos, ops, &mut at),
                    Cos2 => b.pure::<ORDER, 2, 1, 3>(Op::Cos, ops, &mut at),
                    Cos3 => b.pure::<ORDER, 3, 1, 3>(Op::Cos, ops, &mut at),
                    Cos4 => b.pure::<ORDER, 4, 1, 3>(Op::Cos, ops, &mut at),
                    Square1 => b.pure::<ORDER, 1, 1, 3>(Op::Powi(2), ops, &mut at),
                    Square2 => b.pure::<ORDER, 2, 1, 3>(Op::Powi(2), ops, &mut at),
                    Square3 => b.pure::<ORDER, 3, 1, 3>(Op::Powi(2), ops, &mut at),
                    Square4 => b.pure::<ORDER, 4, 1, 3>(Op::Powi(2), ops, &mut at),
                    Cube1 => b.pure::<ORDER, 1, 1, 3>(Op::Powi(3), ops, &mut at),
                    Cube2 => b.pure::<ORDER, 2, 1, 3>(Op::Powi(3), ops, &mut at),
                    Cube3 => b.pure::<ORDER, 3, 1, 3>(Op::Powi(3), ops, &mut at),
                    Cube4 => b.pure::<ORDER, 4, 1, 3>(Op::Powi(3), ops, &mut at),
                    Select1 => b.pure::<ORDER, 1, 3, 5>(Op::Select, ops, &mut at),
                    Select2 => b.pure::<ORDER, 2, 3, 5>(Op::Select, ops, &mut at),
                    Select3 => b.pure::<ORDER, 3, 3, 5>(Op::Select, ops, &mut at),
                    Select4 => b.pure::<ORDER, 4, 3, 5>(Op::Select, ops, &mut at),
                    Other => {
                        let instr = &tape.instrs[ops[at] as usize];
                        at += 1;
                        let value = tape.eval_instr::<ORDER>(instr, b.values, b.d, dd, scratch)?;
                        b.values[instr.out as usize] = value;
                    }
                    CoefMul1 => b.coef_mul::<1, false>(ops, &mut at),
                    CoefMul2 => b.coef_mul::<2, false>(ops, &mut at),
                    CoefMul3 => b.coef_mul::<3, false>(ops, &mut at),
                    CoefMul4 => b.coef_mul::<4, false>(ops, &mut at),
                    CoefMulScaled1 => b.coef_mul::<1, true>(ops, &mut at),
                    CoefMulScaled2 => b.coef_mul::<2, true>(ops, &mut at),
                    CoefMulScaled3 => b.coef_mul::<3, true>(ops, &mut at),
                    CoefMulScaled4 => b.coef_mul::<4, true>(ops, &mut at),
                    CoefScale1 => b.coef_scale::<1>(ops, &mut at),
                    CoefScale2 => b.coef_scale::<2>(ops, &mut at),
                    CoefScale3 => b.coef_scale::<3>(ops, &mut at),
                    CoefScale4 => b.coef_scale::<4>(ops, &mut at),
                    CoefAdd1 => b.coef_add::<1>(ops, &mut at),
                    CoefAdd2 => b.coef_add::<2>(ops, &mut at),
                    CoefAdd3 => b.coef_add::<3>(ops, &mut at),
                    CoefAdd4 => b.coef_add::<4>(ops, &mut at),
                    Tan1x1 => b.tangent::<1, 1, 3>(ops, &mut at),
                    Tan1x2 => b.tangent::<2, 1, 3>(ops, &mut at),
                    Tan1x3 => b.tangent::<3, 1, 3>(ops, &mut at),
                    Tan1x4 => b.tangent::<4, 1, 3>(ops, &mut at),
                    Tan2x1 => b.tangent::<1, 2, 5>(ops, &mut at),
                    Tan2x2 => b.tangent::<2, 2, 5>(ops, &mut at),
                    Tan2x3 => b.tangent::<3, 2, 5>(ops, &mut at),
                    Tan2x4 => b.tangent::<4, 2, 5>(ops, &mut at),
                    Tan3x1 => b.tangent::<1, 3, 7>(ops, &mut at),
                    Tan3x2 => b.tangent::<2, 3, 7>(ops, &mut at),
                    Tan3x3 => b.tangent::<3, 3, 7>(ops, &mut at),
                    Tan3x4 => b.tangent::<4, 3, 7>(ops, &mut at),
                    TanN => {
                        let [dst, n] = words::<2>(ops, at);
                        at += 2;
                        let mut acc = 0.0;
                        for _ in 0..n {
                            let [c, t] = words::<2>(ops, at);
                            acc += term(read(b.d, c), read(b.d, t));
                            at += 2;
                        }
                        write(b.d, dst, acc);
                    }
                }
            }
        }
        debug_assert_eq!(at, ops.len(), "every code read exactly its operands");
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::tape::{compile, Graph, JacobianStrategy, TapeWorkspace};

    /// Every kind of step, four of a kind at one level (codes of every width), a builtin-free
    /// `Other` (`atan`), a square, a `select` with a NaN in its untaken branch, and an output
    /// that is an input.
    fn tape_of_every_kind() -> crate::tape::Function {
        let mut g = Graph::new(4);
        let x: Vec<_> = (0..4).map(|i| g.input(i)).collect();
        let mut outs = vec![x[3]];
        for i in 0..4 {
            let (a, b) = (x[i], x[(i + 1) % 4]);
            let p = g.mul(a, b);
            let q = g.div(a, b);
            let r = g.sub(p, q);
            let e = g.exp(q);
            let s = g.sqrt(e);
            let sin = g.sin(r);
            let cos = g.cos(s);
            let sq = g.mul(r, r);
            let cube = g.powi(e, 3);
            let square = g.powi(sin, 2);
            let at = g.atan(cos);
            let neg = g.neg(at);
            let m1 = g.mul(sq, cube);
            let sum = g.add(m1, square);
            let fused = g.add(sum, neg);
            outs.push(fused);
        }
        // select(x0 > 0, sqrt(x0), -x0): at x0 < 0 the untaken sqrt is NaN.
        let zero = g.constant(0.0);
        let cond = g.gt(x[0], zero);
        let root = g.sqrt(x[0]);
        let minus = g.neg(x[0]);
        outs.push(g.select(cond, root, minus));
        compile(&g, &outs).expect("outputs belong to the graph")
    }

    #[test]
    fn the_program_computes_the_sweeps_numbers() {
        let tape = tape_of_every_kind();
        let (n, m) = (tape.n_inputs(), tape.n_outputs());
        let mut ws = TapeWorkspace::new(&tape);
        for x in [[0.7, 1.3, 2.1, 0.4], [-0.7, 1.1, 0.9, 1.6]] {
            // Values: the program's value steps against the sweep (forward mode, 0 directions).
            let (mut by_program, mut by_sweep) = (vec![0.0; m], vec![0.0; m]);
            tape.eval(&mut ws, &x, &mut by_program).expect("finite");
            tape.forward(&mut ws, &x, &[], 0, &mut by_sweep, &mut [])
                .expect("finite");
            assert_eq!(by_program, by_sweep, "values at {x:?}");
            // The Jacobian: its values are the same numbers, its derivatives agree with
            // dense forward mode (summed in another order).
            let (mut f, mut jac) = (vec![0.0; m], vec![0.0; m * n]);
            tape.jacobian_with(
                JacobianStrategy::SparseForward,
                &mut ws,
                &x,
                &mut f,
                &mut jac,
            )
            .expect("finite");
            assert_eq!(f, by_sweep, "values with the Jacobian at {x:?}");
            let mut dense = vec![0.0; m * n];
            tape.jacobian_with(
                JacobianStrategy::DenseForward,
                &mut ws,
                &x,
                &mut f,
                &mut dense,
            )
            .expect("finite");
            for (k, (a, b)) in jac.iter().zip(&dense).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-13 * (1.0 + b.abs()),
                    "J[{}, {}] = {a} vs {b} at {x:?}",
                    k / n,
                    k % n
                );
            }
        }
        let (steps, dispatches) = tape.jacobian_program_size();
        assert!(
            dispatches < steps,
            "{steps} steps in {dispatches} dispatches"
        );
    }
}
