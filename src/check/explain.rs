//! The long explanations of every error code, printed by `ocp explain CODE`. One table, so
//! that docs/errors.md and the tests can check that every code the checker emits is here.

/// (code, one-line title, long explanation)
pub const CODES: &[(&str, &str, &str)] = &[
    ("E0101", "syntax error", "The parser expected something else at this point. The message lists what it expected in the language's own words (`{`, a name, a unit such as `[km]`). Common causes: a missing closing bracket, a keyword used as a name (`end`, `path`, `final`...), a space between a function name and its `(`, or a strict `<` in a constraint (constraints use `<=`, `>=`, `==`)."),
    ("E0102", "number literal out of range", "A number does not fit in a 64-bit float: it is too large (`1e999`) or so small that it would read as 0 (`1e-999`). Write a smaller number (or 0); an unbounded bound is written `inf`."),
    ("E0103", "chained comparison in a condition", "A condition such as `a < b < c` is ambiguous. Join comparisons with `&&`: `a < b && b < c`. (Double-sided constraints `lo <= x <= hi` are allowed in constraint blocks.)"),
    ("E0104", "not-a-number is not a value", "`nan` (in any case) is read as a number so that it meets this message: a mission's quantities are real numbers, and NaN would poison every expression it enters. Write the number meant; an unbounded bound is written `inf`."),
    ("E0105", "a chained comparison joined across lines", "A double constraint `a >= b >= c` (or `lo <= x <= hi`) whose middle term has a line that starts with `+` or `-` (W0105) is almost always two constraints that the line has joined: `35.82 - 0.222*x10 >= 0` followed by `-133 + 3*x7 >= 0`. Separate them with `;`. A double constraint may span lines otherwise (`0 <=` then `x + y <= 4`)."),
    ("W0105", "a constraint continued on a line that starts with `+` or `-`", "Statements may be separated by newlines, but a line that starts with a binary `+` or `-` is read as the rest of the line above. In a constraint block that may join two constraints: `35.82 - 0.222*x10 >= 0` followed on the next line by `-133 + 3*x7 >= 0` is one chained constraint `35.82 - 0.222*x10 >= 0 - 133 + 3*x7 >= 0`. End the first constraint with `;`, start the second with `0 - 133 + ...`, or, to continue an expression on purpose, put it in parentheses (inside parentheses no warning is given). Elsewhere (`let`, `der`, costs) no statement starts with `+` or `-`, and a line that does is a continuation without a warning."),
    ("E0201", "unresolved name", "The name is not defined in this scope. Names come from the file's own items, imports (`import earth.{mu}` or `earth.mu`), the model's arguments, states, controls and lets, and the built-ins. A `help:` line suggests a close name when there is one."),
    ("E0202", "duplicate definition", "Two items, states, controls, lets or arguments have the same name in one scope. Rename one; imports can be renamed with `as`."),
    ("E0203", "unknown stdlib module", "A bare module name in `import NAME` refers to `stdlib/NAME.ocp`, shipped in the binary (or in the folder named by `OCP_STDLIB`). No such module exists. A file beside the mission is imported by a quoted path: `import \"vehicle.ocp\" as veh`."),
    ("E0205", "import or include cycle", "A file imports or includes itself, directly or through other files. Move the shared items into a third file that both import."),
    ("E0206", "name not defined in module", "The module exists but does not define this name. Only a module's own constants, functions, tables and models can be imported (not what it imports itself)."),
    ("E0207", "imported file without a name", "A quoted file import needs a namespace or a list: `import \"file.ocp\" as name` or `import \"file.ocp\".{a, b}`. A stdlib module is named by itself (`import earth` gives `earth.mu`)."),
    ("E0208", "mission items in an imported module", "Imported modules are libraries: constants, functions, tables and models. Parameters, phases, costs, outputs, settings and solve steps belong to the mission; to share a phase structure between missions, `include` the file instead."),
    ("E0209", "value not available here", "The name exists but cannot be used here: time `t` outside models and phases, mission parameters in constants or grids, phase values (`P.end.x`, `P.duration`, `P.integral(e)`) outside costs, mission constraints, outputs and event constraints, or a dotted name on something that is not a module or a phase."),
    ("E0210", "`inf` outside a bound", "`inf` (positive infinity) is only allowed as a bound, e.g. `state h [m] in [0, inf]` or `x in [-inf, 5]`."),
    ("E0211", "constant defined in terms of itself", "Constants are evaluated when compiling; a constant that depends on itself, directly or through others, has no value."),
    ("E0212", "not a compile-time constant", "A `const` must be computable when compiling: numbers with units, other constants, `pi`, math functions and user functions of constants. Tables, the atmosphere and coast functions, parameters and states are not constant."),
    ("E0213", "constant expression is not a finite number", "A constant expression (a `const`, a bound, a guess, a nominal value, or a constant part of any expression) evaluates to infinity or NaN: an overflow (`1e308 * 10`), a division by zero (`1/0`), `log(0)`, `sqrt(-1)`, `inf - inf`. Every value must be a finite number; check the expression. (`inf` itself is written in bounds only.)"),
    ("E0301", "dimension mismatch", "The two sides of `+`, `-`, a comparison, a constraint, `min`/`max`/`atan2`/`hypot`, an `if`, or a function argument have different physical dimensions (for example `m + m/s`). The labels say the dimension of each side. Convert one side, e.g. multiply a speed by a time."),
    ("E0302", "unknown unit", "The unit name is not known. Units are SI names (`m`, `kg`, `s`, `A`, `K`, `mol`, `cd`, `N`, `Pa`, `J`, `W`, `Hz`, `g`, `bar`, `rad`) with prefixes `n u m c k M G`, and `t`, `min`, `h`, `day`, `deg`, `ft`, `nmi`, `lbm`, `lbf`, `slug`."),
    ("E0303", "function needs a dimensionless argument", "`exp`, `log`, `sin`, `cos`, `tan`, `asin`, `acos` and `atan` need dimensionless arguments (angles are dimensionless; `deg` is a dimensionless factor). `sin` of a length is an error: divide by a reference length first."),
    ("E0304", "bad exponent", "In `x ^ k` the exponent must be dimensionless; when `x` has a dimension, `k` must be a compile-time constant and every resulting unit exponent an integer (`(m^2)^0.5` is `m`, but `m^0.5` is an error)."),
    ("E0305", "square root of odd dimension", "`sqrt` halves unit exponents, so they must be even: `sqrt(m^2/s^2)` is `m/s`, `sqrt(m)` is an error."),
    ("E0306", "derivative with the wrong dimension", "`der x = e` needs `e` in the state's unit per second: a state in `m` has a derivative in `m/s`, a mass in `kg` one in `kg/s`."),
    ("E0307", "value of the wrong dimension for its declaration", "A value does not have the dimension its declaration states: a bound, nominal or guess of a state or parameter, a model argument, a function's declared result, an initial value or a jump. A plain number takes the declared unit; any other expression must have its dimension."),
    ("E0308", "condition and number confused", "A comparison (a condition) was used as a number, or a number where a condition is expected (the condition of `if`, the operands of `&&`, `||`, `!`)."),
    ("E0309", "ambiguous number without a unit", "A number without a unit is read in the declared unit of the quantity it sets (`initial { gamma = 90 }` for `state gamma [deg]` is 90 degrees), but only when it is a single plain number. Two cases are ambiguous and rejected instead of guessed: an expression of unit-less numbers such as `2 * 45` for a quantity declared in a dimensionless unit with a factor (`deg`), and a constraint that bounds such a quantity by a plain number other than 0 (`gamma <= 30`: degrees or radians?). Write one number (`90`), or give the unit (`30 [deg]`, `0.5 [rad]`)."),
    ("E0401", "wrong number of arguments", "A function, table or built-in was called with the wrong number of arguments. The message gives its signature."),
    ("E0402", "not a function, or a function used as a value", "Only functions, tables and built-ins can be called; a constant, parameter, state or model cannot. Conversely a function must be called with arguments. Note that a product needs `*`: `a * (b + c)`, not `a(b + c)`."),
    ("E0403", "recursive function", "Functions are inlined into the expression graph, so a function cannot call itself, directly or through other functions."),
    ("E0501", "state without a derivative", "Every state of a model needs exactly one `der NAME = EXPR`."),
    ("E0502", "state with two derivatives", "A state has more than one `der` line; keep one."),
    ("E0503", "derivative of a non-state", "`der NAME` names a control, a let, an argument or nothing: only states have derivatives. Declare it with `state NAME [unit]`."),
    ("E0504", "model arguments", "A phase gives a model an argument it does not have, gives one twice, gives too many positional arguments, or leaves out an argument that has no default."),
    ("E0505", "model argument depends on a state", "The arguments a phase gives its model may depend on constants, mission parameters and the time `t`, but not on the model's states or controls (they are fixed per phase, not per instant)."),
    ("E0506", "not a state or control of the model", "An `initial` fixing, a jump, a guess, a `control` line or a node bound names something that is not a state (or control) of the phase's model."),
    ("E0601", "unknown `after` target", "`after P` names a phase that does not exist."),
    ("E0602", "cycle in the phase graph", "Following `after` and `branch` links from this phase comes back to it. The phase graph must be a tree whose roots are phases without `after`."),
    ("E0603", "two predecessors", "A phase starts from exactly one phase: `after a, b` is not allowed. Use a branch for a second chain."),
    ("E0604", "two `after` successors", "Only one phase may continue a chain with `after P`; other phases starting at P's end are branches: `branch NAME: MODEL from P.end { ... }`."),
    ("E0605", "branch from a missing phase", "`branch NAME: MODEL from P.end` needs an existing phase P, and the start point is written `P.end`."),
    ("E0606", "unmapped state across a link", "When a phase follows another (after or branch), each of its states takes the predecessor's state of the same name unless a `jump` sets it. A state with no counterpart in the predecessor's model (or of another dimension) must be set in `jump { x = ... }`; `x -= ...` and `x += ...` need the predecessor to have `x`."),
    ("E0607", "time bounds that cannot be met", "Along the phase graph, a phase's end time must come after its start (the predecessor's end). The fixed or bounded times given make that impossible, or a duration is negative."),
    ("E0608", "conflicting phase times", "A phase gives `start`, `end` or `duration` twice, gives both `end` and `duration`, or sets `start` although it follows another phase (it starts when that one ends)."),
    ("E0609", "jump without a predecessor", "A `jump` block changes states at the link from the predecessor; a root phase has none. Fix its start state in `initial { x = ... }`."),
    ("E0701", "empty bounds", "The lower bound is greater than the upper bound."),
    ("W0702", "guess outside its bounds (projected)", "A constant initial guess (of a parameter, a phase time, a state or a control) lies outside the bounds of the same quantity. As IPOPT does with its starting point, the guess is projected onto the nearer bound and the solve starts there; the warning names that value in the declared unit. Move the guess inside the bounds to start elsewhere, or widen the bounds if the guess is right."),
    ("E0703", "bad grid", "A count of intervals must be at least 1; an explicit grid (and `at tau`) is in normalised time τ and must increase strictly from 0 to 1."),
    ("E0704", "table axis not increasing", "Table axis values must increase strictly (no duplicates, sorted)."),
    ("E0705", "table shape", "The table's data does not match its signature: a 1-D table lists `x: y` pairs, a 2-D table gives the second axis (`name: [...]`) and rows of the same length; each axis needs at least two points."),
    ("E0706", "table data file", "The CSV file of a table cannot be read, or a line is not numbers. 1-D files hold two columns (an optional header row is skipped); 2-D files have a header row with the second axis and a first column with the first axis."),
    ("E0707", "unknown option", "Table methods are `pchip` (monotone cubic, C1; the default when a table names none, docs/language.md §3), `linear` (kinks at the knots) and `spline` (natural cubic, 1-D only); outside rules `clamp` (the default), `extrapolate`, `strict`. Control parametrisations are `linear` and `constant`."),
    ("E0708", "bad nominal value", "A nominal (scaling) value must be positive and finite."),
    ("W0709", "control without bounds", "A control declared without `in [lo, hi]` may take any value: the optimum can then lie where the model is no longer valid (a thrust above the engine's, a negative mass flow), or the problem may have no finite optimum. Bound the control, or write `in [-inf, inf]` to say that it is free (an angle on a circle, for example); that silences the warning."),
    ("E0801", "objective of mixed dimensions", "The terms of the objective have different dimensions (for example a mass plus a time). Every term must have one dimension; weight terms by constants with units to combine them."),
    ("E0802", "two objectives", "A mission has at most one `minimize` or `maximize`."),
    ("E0803", "unknown setting", "The setting key is not one of the documented keys (docs/solver.md)."),
    ("E0804", "`without` names no constraint", "A solve step leaves out constraints by name; name a constraint with `name: a <= b`."),
    ("E0805", "setting value of the wrong kind", "The value does not fit the setting: a number, a whole number, a time, `true`/`false`, or one of the listed strings."),
    ("E0806", "output unit of the wrong dimension", "`output NAME = EXPR [unit]` reports EXPR in the unit, so both must have one dimension."),
    ("E0807", "duplicate constraint name", "Constraint names are unique within a phase and within the mission's `constraints` blocks. The same name in several phases names all of them (`without unit` leaves out every constraint named `unit`)."),
    ("E0808", "constraint form", "`x = v` fixes a value only in `initial` blocks; elsewhere write `x == v`. A double comparison is `lo <= x <= hi` (or `hi >= x >= lo`)."),
    ("E0901", "empty file", "The input file is empty (or holds only whitespace)."),
    ("E0902", "binary file", "The input holds NUL bytes: it is not `.ocp` text."),
    ("E0903", "not UTF-8", "The input is not valid UTF-8 text. Save it as UTF-8."),
    ("E0904", "missing file", "The file named on the command line, in an import or an include does not exist or cannot be read. Relative paths are resolved from the folder of the file that names them."),
    ("E0905", "directory instead of a file", "A directory was given where a `.ocp` file is expected."),
    ("E0906", "nested too deeply", "Brackets, `if` expressions or operator chains nest deeper than the compiler accepts (200 levels). Split the expression with `let` bindings or constants."),
    ("E0907", "file too large", "Input files are limited to 16 MiB."),
];

/// The explanation of `code` (case-insensitive), as printed by `ocp explain`.
pub fn explain(code: &str) -> Option<String> {
    let code = code.to_ascii_uppercase();
    CODES
        .iter()
        .find(|(c, _, _)| *c == code)
        .map(|(c, title, text)| format!("{c}: {title}\n\n{text}\n"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_and_sorted() {
        // Sorted by number, E before W; a warning sits among the errors of its group.
        for w in CODES.windows(2) {
            let key = |c: &str| (c[1..].to_string(), c[..1].to_string());
            assert!(key(w[0].0) < key(w[1].0), "{} before {}", w[0].0, w[1].0);
        }
        assert!(explain("e0301")
            .unwrap()
            .starts_with("E0301: dimension mismatch"));
        assert!(explain("E9999").is_none());
    }

    #[test]
    fn docs_errors_md_lists_every_code() {
        let table = include_str!("../../docs/errors.md");
        for (code, title, _) in CODES {
            assert!(
                table.contains(&format!("| {code} | {} |", title.replace('\\', ""))),
                "{code} missing from docs/errors.md"
            );
        }
    }
}
