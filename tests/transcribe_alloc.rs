//! Evaluating the shooting NLP allocates nothing once it is built: a counting global
//! allocator (per thread, so that the test harness's other threads do not count) around
//! `eval_functions`, `eval_derivatives` and `eval_hessian` of missions with path constraints, quadratures,
//! several phases and links, with free and with frozen step sequences.

mod transcribe_support;

use ocp::nlp::Nlp;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use transcribe_support::shooting;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded to the system allocator unchanged; the counter is a
// thread-local `Cell` with a const initialiser, which does not allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` above.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        // SAFETY: as for `alloc` and `dealloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_of(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn evaluations_do_not_allocate() {
    for path in ["models/classic/goddard.ocp", "models/classic/delta3.ocp"] {
        let mut nlp = shooting(path, true);
        let x = nlp.initial_point();
        let mut g = vec![0.0; nlp.n_cons()];
        let mut grad = vec![0.0; nlp.n_vars()];
        let mut jac = vec![0.0; nlp.jacobian_pattern().nnz()];
        let mut hess = vec![0.0; nlp.hessian_pattern().map_or(0, |p| p.nnz())];
        let lambda: Vec<f64> = (0..nlp.n_cons()).map(|i| (i as f64).sin()).collect();
        for frozen in [false, true] {
            if frozen {
                nlp.freeze_steps(&x).expect("the guess evaluates");
            }
            // The first evaluation may size the integrators' step records.
            nlp.eval_functions(&x, &mut g).expect("the guess evaluates");
            nlp.eval_derivatives(&x, &mut grad, &mut jac)
                .expect("derivatives at the guess");
            // The first Hessian sizes the second-order pass's stage records.
            nlp.eval_hessian(&x, 1.0, &lambda, &mut hess)
                .expect("the Hessian at the guess");
            let values = allocations_of(|| {
                nlp.eval_functions(&x, &mut g).expect("the guess evaluates");
            });
            let derivatives = allocations_of(|| {
                nlp.eval_derivatives(&x, &mut grad, &mut jac)
                    .expect("derivatives at the guess");
            });
            let hessian = allocations_of(|| {
                nlp.eval_hessian(&x, 1.0, &lambda, &mut hess)
                    .expect("the Hessian at the guess");
            });
            eprintln!("{path} frozen={frozen}: {values}, {derivatives} and {hessian} allocations");
            assert_eq!(hessian, 0, "{path} frozen={frozen}: eval_hessian allocates");
            assert_eq!(
                values, 0,
                "{path} frozen={frozen}: eval_functions allocates"
            );
            assert_eq!(
                derivatives, 0,
                "{path} frozen={frozen}: eval_derivatives allocates"
            );
        }
    }
}
