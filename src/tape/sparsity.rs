//! Structural sparsity of a tape: which inputs each slot depends on through derivatives
//! (which the Jacobian plan builds on, and from which `Function::jacobian_pattern` reads the
//! Jacobian pattern, outputs x inputs) and the Hessian pattern of `w^T f` for any weights `w`.
//!
//! "Structural" means: an entry outside the pattern is zero at every point; an entry inside
//! may happen to be zero. Conditions (comparisons, `and`, `or`, `not`) and the condition of a
//! `select` carry no derivative, so they add no dependency; both branches of a `select` do
//! (the branch taken may change from one point to the next).

use super::data::Tape;

/// A sparsity pattern in compressed sparse row form: the columns of row `r` are
/// `cols[row_offsets[r]..row_offsets[r + 1]]`, strictly increasing.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct SparsityPattern {
    pub n_rows: usize,
    pub n_cols: usize,
    pub row_offsets: Vec<usize>,
    pub cols: Vec<usize>,
}

impl SparsityPattern {
    pub fn nnz(&self) -> usize {
        self.cols.len()
    }

    /// The columns of row `r`.
    pub fn row(&self, r: usize) -> &[usize] {
        &self.cols[self.row_offsets[r]..self.row_offsets[r + 1]]
    }

    pub fn contains(&self, r: usize, c: usize) -> bool {
        r < self.n_rows && self.row(r).binary_search(&c).is_ok()
    }

    /// The (row, col) pairs, row by row.
    pub fn entries(&self) -> Vec<(usize, usize)> {
        (0..self.n_rows)
            .flat_map(|r| self.row(r).iter().map(move |&c| (r, c)))
            .collect()
    }

    pub(super) fn from_rows(n_cols: usize, rows: Vec<Vec<usize>>) -> SparsityPattern {
        let mut row_offsets = vec![0];
        let mut cols = Vec::new();
        for row in &rows {
            cols.extend_from_slice(row);
            row_offsets.push(cols.len());
        }
        SparsityPattern {
            n_rows: rows.len(),
            n_cols,
            row_offsets,
            cols,
        }
    }
}

/// The sorted input indices each slot depends on through nonzero derivatives.
pub(crate) fn slot_dependencies(tape: &Tape) -> Vec<Vec<u32>> {
    let mut deps: Vec<Vec<u32>> = vec![Vec::new(); tape.n_slots];
    for (i, d) in deps.iter_mut().enumerate().take(tape.n_inputs) {
        d.push(i as u32);
    }
    for instr in &tape.instrs {
        let mut set: Vec<u32> = Vec::new();
        for (j, &a) in tape.args_of(instr).iter().enumerate() {
            if tape.has_partial(instr, j) {
                set = union(&set, &deps[a as usize]);
            }
        }
        deps[instr.out as usize] = set;
    }
    deps
}

/// Which instructions can influence an output through nonzero derivatives.
pub(crate) fn derivative_live(tape: &Tape) -> Vec<bool> {
    let mut live_slot = vec![false; tape.n_slots];
    for &s in &tape.outputs {
        live_slot[s as usize] = true;
    }
    let mut live = vec![false; tape.instrs.len()];
    for (k, instr) in tape.instrs.iter().enumerate().rev() {
        if live_slot[instr.out as usize] {
            live[k] = true;
            for (j, &a) in tape.args_of(instr).iter().enumerate() {
                if tape.has_partial(instr, j) {
                    live_slot[a as usize] = true;
                }
            }
        }
    }
    live
}

fn union(a: &[u32], b: &[u32]) -> Vec<u32> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        if a[i] < b[j] {
            out.push(a[i]);
            i += 1;
        } else if b[j] < a[i] {
            out.push(b[j]);
            j += 1;
        } else {
            out.push(a[i]);
            i += 1;
            j += 1;
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

impl Tape {
    /// The structural pattern of the lower triangle (row >= col) of the Hessian of `w^T f`
    /// (n_inputs x n_inputs), valid for every weight vector `w`.
    pub fn hessian_pattern(&self) -> SparsityPattern {
        let deps = slot_dependencies(self);
        let live = derivative_live(self);
        let n = self.n_inputs;
        let mut rows: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (k, instr) in self.instrs.iter().enumerate() {
            if !live[k] {
                continue;
            }
            let args = self.args_of(instr);
            for i in 0..args.len() {
                for j in 0..=i {
                    if !self.has_second_partial(instr, i, j)
                        || !self.has_partial(instr, i)
                        || !self.has_partial(instr, j)
                    {
                        continue;
                    }
                    for &p in &deps[args[i] as usize] {
                        for &q in &deps[args[j] as usize] {
                            let (r, c) = if p >= q { (p, q) } else { (q, p) };
                            rows[r as usize].push(c as usize);
                        }
                    }
                }
            }
        }
        for row in &mut rows {
            row.sort_unstable();
            row.dedup();
        }
        SparsityPattern::from_rows(n, rows)
    }
}
