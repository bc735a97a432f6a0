//! Tables: their signature, options and data (inline or CSV beside the `.ocp` file), loaded,
//! validated (strictly increasing axes, rectangular shapes, finite numbers) and converted to SI.

use super::expr::UnitOf;
use super::{load, Checker, Origin};
use crate::diag::{Diagnostic, Span};
use crate::ir::{self, Dim};
use crate::syntax::ast;

/// The method of a table that names none: pchip, everywhere (docs/language.md §3). C1 so that a
/// table read inside the dynamics (a drag coefficient against Mach) keeps the shooting
/// functions differentiable in the NLP variables, and monotone between the knots so that it
/// adds no wiggles to the data. Not chosen by where the table is used: the same table gives the
/// same numbers in the dynamics, a cost and an output.
pub(crate) const DEFAULT_METHOD: ir::Interpolation = ir::Interpolation::Pchip;

/// Data read from a table's source, in the units of its signature.
struct RawTable {
    axes: Vec<Vec<f64>>,
    values: Vec<f64>,
    /// Span to blame for each axis (the source, or the row list).
    axis_spans: Vec<Span>,
}

/// A table's signature and options, checked.
struct TableSpec {
    /// Each axis's name and unit.
    axes: Vec<(String, UnitOf)>,
    /// The unit of the values.
    result: UnitOf,
    method: ir::Interpolation,
    outside: ir::Outside,
}

impl Checker<'_> {
    /// Checks table `id` if not yet done; false if it failed.
    pub(crate) fn ensure_table(&mut self, id: ir::TableId) -> bool {
        if self.tables[id].done {
            return self.tables[id].ok;
        }
        self.tables[id].done = true;
        let decl = self.tables[id].decl.clone();
        let origin = self.tables[id].origin.clone();
        let (axes, result, units_ok) = self.table_units(&decl);
        let (method, outside, options_ok) = self.table_options(&decl);
        let shape_ok = self.table_shape(&decl, method);
        let ok = units_ok & options_ok & shape_ok;
        let raw = if ok {
            self.table_data(&decl, &origin)
        } else {
            None
        };
        let Some(raw) = raw else {
            self.tables[id].ok = false;
            return false;
        };
        if !self.table_axes_valid(&decl, &raw) {
            self.tables[id].ok = false;
            return false;
        }
        let spec = TableSpec {
            axes,
            result,
            method,
            outside,
        };
        self.record_table(id, &decl, &raw, spec);
        self.tables[id].ok = true;
        true
    }

    /// The units of the axes and of the values (an unknown unit is reported: false).
    fn table_units(&mut self, decl: &ast::TableDecl) -> (Vec<(String, UnitOf)>, UnitOf, bool) {
        let mut ok = true;
        let mut axes = Vec::new();
        for a in &decl.axes {
            match self.declared_unit(a.unit.as_ref()) {
                Some(u) => axes.push((a.name.name.clone(), u)),
                None => ok = false,
            }
        }
        let result = self
            .declared_unit(Some(&decl.result_unit))
            .unwrap_or_else(|| {
                ok = false;
                UnitOf {
                    unit: ir::DeclaredUnit::si(),
                    dim: Dim::NONE,
                }
            });
        (axes, result, ok)
    }

    /// The interpolation method and the rule outside the table (an unknown option is
    /// reported: false).
    fn table_options(&mut self, decl: &ast::TableDecl) -> (ir::Interpolation, ir::Outside, bool) {
        let mut ok = true;
        let mut method = DEFAULT_METHOD;
        let mut outside = ir::Outside::Clamp;
        for opt in &decl.options {
            match opt.name.as_str() {
                "linear" => method = ir::Interpolation::Linear,
                "pchip" => method = ir::Interpolation::Pchip,
                "spline" => method = ir::Interpolation::Spline,
                "clamp" => outside = ir::Outside::Clamp,
                "extrapolate" => outside = ir::Outside::Extrapolate,
                "strict" => outside = ir::Outside::Strict,
                other => {
                    self.report(
                        Diagnostic::error("E0707", format!("unknown table option `{other}`"))
                            .with_primary(opt.span, "not an interpolation method or outside rule")
                            .with_help(match super::suggest::closest(other, ["pchip", "linear", "spline", "clamp", "extrapolate", "strict"].into_iter()) {
                                Some(s) => format!("did you mean `{s}`?"),
                                None => "methods: `pchip` (the default), `linear`, `spline`; outside the table: `clamp` (the default), `extrapolate`, `strict`".to_string(),
                            }),
                    );
                    ok = false;
                }
            }
        }
        (method, outside, ok)
    }

    /// One or two axes, and `spline` on one only (reported: false).
    fn table_shape(&mut self, decl: &ast::TableDecl, method: ir::Interpolation) -> bool {
        let mut ok = true;
        if decl.axes.is_empty() || decl.axes.len() > 2 {
            let span = decl.name.span;
            self.report(
                Diagnostic::error(
                    "E0705",
                    format!(
                        "table `{}` has {} axes; tables have one or two",
                        decl.name.name,
                        decl.axes.len()
                    ),
                )
                .with_primary(span, "one or two axes expected"),
            );
            ok = false;
        }
        if method == ir::Interpolation::Spline && decl.axes.len() == 2 {
            if let Some(opt) = decl.options.iter().find(|o| o.name == "spline") {
                self.report(
                    Diagnostic::error("E0707", "`spline` is for 1-D tables only")
                        .with_primary(opt.span, "a 2-D table")
                        .with_help(
                            "use `linear` (bilinear) or `pchip` (bicubic Hermite) for 2-D tables",
                        ),
                );
                ok = false;
            }
        }
        ok
    }

    /// Whether every axis increases strictly and has enough points (each problem reported).
    fn table_axes_valid(&mut self, decl: &ast::TableDecl, raw: &RawTable) -> bool {
        let mut ok = true;
        for (k, axis) in raw.axes.iter().enumerate() {
            if let Some(bad) = axis
                .windows(2)
                .position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
            {
                let name = decl
                    .axes
                    .get(k)
                    .map_or(String::new(), |a| a.name.name.clone());
                self.report(
                    Diagnostic::error(
                        "E0704",
                        format!(
                            "axis `{name}` of table `{}` does not increase strictly",
                            decl.name.name
                        ),
                    )
                    .with_primary(
                        raw.axis_spans[k],
                        format!("value {} is followed by {}", axis[bad], axis[bad + 1]),
                    )
                    .with_help("sort the rows by the axis value and remove duplicates"),
                );
                ok = false;
            }
            // Two points suffice for every method: with two knots the pchip and natural-spline
            // slopes are both the secant, so the cubic is the straight line, as `linear`.
            if axis.len() < 2 {
                self.report(
                    Diagnostic::error(
                        "E0705",
                        format!(
                            "table `{}` needs at least 2 points on each axis",
                            decl.name.name
                        ),
                    )
                    .with_primary(raw.axis_spans[k], format!("{} point(s)", axis.len())),
                );
                ok = false;
            }
        }
        ok
    }

    /// The checked table in SI into `program.tables[id]`, and its plain numbers.
    fn record_table(
        &mut self,
        id: ir::TableId,
        decl: &ast::TableDecl,
        raw: &RawTable,
        spec: TableSpec,
    ) {
        let TableSpec {
            axes,
            result,
            method,
            outside,
        } = spec;
        // Table numbers are plain numbers in the signature's units: recorded once per axis
        // and once for the values (the first number of each), not number by number.
        let mut noted = |site, first: Option<&f64>, u: &UnitOf| {
            if let Some(&v) = first {
                self.program.plain_numbers.push(ir::PlainNumber {
                    site,
                    written: v,
                    si: v * u.unit.factor,
                    unit: u.unit.text.clone(),
                    span: decl.name.span,
                });
            }
        };
        for (vals, (_, u)) in raw.axes.iter().zip(&axes) {
            noted(ir::UnitSite::TableAxis, vals.first(), u);
        }
        noted(ir::UnitSite::TableValue, raw.values.first(), &result);
        let ir_axes = raw
            .axes
            .iter()
            .zip(&axes)
            .map(|(vals, (name, u))| ir::TableAxis {
                name: name.clone(),
                dim: u.dim,
                values: vals.iter().map(|v| v * u.unit.factor).collect(),
            })
            .collect();
        self.program.tables[id] = ir::Table {
            name: decl.name.name.clone(),
            axes: ir_axes,
            values: raw.values.iter().map(|v| v * result.unit.factor).collect(),
            result_dim: result.dim,
            method,
            outside,
            span: decl.name.span,
        };
    }

    fn table_data(&mut self, decl: &ast::TableDecl, origin: &Origin) -> Option<RawTable> {
        let n_axes = decl.axes.len();
        match &decl.source {
            ast::TableSource::Pairs(pairs) => {
                if n_axes != 1 {
                    self.shape_error(
                        decl,
                        decl.name.span,
                        "a 2-D table needs a second axis `name: [...]` and rows",
                    );
                    return None;
                }
                let span = pairs
                    .first()
                    .map_or(decl.name.span, |p| p.2)
                    .to(pairs.last().map_or(decl.name.span, |p| p.2));
                Some(RawTable {
                    axes: vec![pairs.iter().map(|p| p.0).collect()],
                    values: pairs.iter().map(|p| p.1).collect(),
                    axis_spans: vec![span],
                })
            }
            ast::TableSource::Grid {
                axis_name,
                axis,
                axis_span,
                rows,
            } => {
                if n_axes != 2 {
                    self.shape_error(decl, *axis_span, "a 1-D table lists `x: y` pairs");
                    return None;
                }
                if axis_name.name != decl.axes[1].name.name {
                    self.report(
                        Diagnostic::error(
                            "E0705",
                            format!(
                                "the second axis of `{}` is `{}`, not `{}`",
                                decl.name.name, decl.axes[1].name.name, axis_name.name
                            ),
                        )
                        .with_primary(axis_name.span, "does not match the signature")
                        .with_secondary(decl.axes[1].name.span, "the second axis"),
                    );
                    return None;
                }
                let mut values = Vec::new();
                let mut ok = true;
                for (_, row, span) in rows {
                    if row.len() != axis.len() {
                        self.report(
                            Diagnostic::error(
                                "E0705",
                                format!(
                                    "a row of `{}` has {} values; the axis `{}` has {}",
                                    decl.name.name,
                                    row.len(),
                                    axis_name.name,
                                    axis.len()
                                ),
                            )
                            .with_primary(*span, format!("{} values", row.len()))
                            .with_secondary(*axis_span, format!("{} axis values", axis.len())),
                        );
                        ok = false;
                    }
                    values.extend_from_slice(row);
                }
                if !ok {
                    return None;
                }
                let rows_span = rows
                    .first()
                    .map_or(*axis_span, |r| r.2)
                    .to(rows.last().map_or(*axis_span, |r| r.2));
                Some(RawTable {
                    axes: vec![rows.iter().map(|r| r.0).collect(), axis.clone()],
                    values,
                    axis_spans: vec![rows_span, *axis_span],
                })
            }
            ast::TableSource::Csv { path, span } => {
                let target = origin.join(path);
                let bytes = match &target {
                    Origin::Disk(p) => load::read(self.world, p, *span).map(String::into_bytes),
                    Origin::Stdlib(rel) => match self.world.stdlib(rel) {
                        Some(Ok(b)) => Ok(b),
                        _ => Err(Diagnostic::error(
                            "E0706",
                            format!("cannot find table data `{path}`"),
                        )
                        .with_primary(*span, "no such file in the stdlib")),
                    },
                };
                let text = match bytes.and_then(|b| load::decode(path, b, *span)) {
                    Ok(t) => t,
                    Err(mut d) => {
                        d.code = "E0706";
                        self.report(d);
                        return None;
                    }
                };
                self.parse_csv(decl, &text, path, *span)
            }
        }
    }

    fn shape_error(&mut self, decl: &ast::TableDecl, span: Span, help: &str) {
        self.report(
            Diagnostic::error(
                "E0705",
                format!(
                    "the data of `{}` does not match its {} axes",
                    decl.name.name,
                    decl.axes.len()
                ),
            )
            .with_primary(span, "wrong shape")
            .with_help(help.to_string()),
        );
    }

    fn csv_error(&mut self, path: &str, line: usize, message: String, span: Span) {
        self.report(
            Diagnostic::error(
                "E0706",
                format!("table data `{path}`, line {line}: {message}"),
            )
            .with_primary(span, "data loaded from here"),
        );
    }

    fn parse_csv(
        &mut self,
        decl: &ast::TableDecl,
        text: &str,
        path: &str,
        span: Span,
    ) -> Option<RawTable> {
        let mut rows: Vec<(usize, Vec<&str>)> = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            rows.push((i + 1, line.split([',', ';', '\t']).map(str::trim).collect()));
        }
        let number = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite());
        let two_d = decl.axes.len() == 2;
        // A first row that is not all numbers is a header: skipped for 1-D tables, the
        // second axis for 2-D tables.
        let header = rows
            .first()
            .is_some_and(|(_, r)| r.iter().any(|c| number(c).is_none()));
        if two_d {
            let Some((hline, head)) = rows.first().cloned() else {
                self.csv_error(path, 1, "no rows".into(), span);
                return None;
            };
            let mut axis2 = Vec::new();
            for c in head.iter().skip(1) {
                match number(c) {
                    Some(v) => axis2.push(v),
                    None => {
                        self.csv_error(
                            path,
                            hline,
                            format!("`{c}` is not a number (the header row holds the second axis)"),
                            span,
                        );
                        return None;
                    }
                }
            }
            let mut axis1 = Vec::new();
            let mut values = Vec::new();
            for (line, r) in rows.iter().skip(1) {
                if r.len() != axis2.len() + 1 {
                    self.csv_error(
                        path,
                        *line,
                        format!("{} columns, expected {}", r.len(), axis2.len() + 1),
                        span,
                    );
                    return None;
                }
                for (k, c) in r.iter().enumerate() {
                    let Some(v) = number(c) else {
                        self.csv_error(path, *line, format!("`{c}` is not a number"), span);
                        return None;
                    };
                    if k == 0 {
                        axis1.push(v);
                    } else {
                        values.push(v);
                    }
                }
            }
            return Some(RawTable {
                axes: vec![axis1, axis2],
                values,
                axis_spans: vec![span, span],
            });
        }
        let mut axis = Vec::new();
        let mut values = Vec::new();
        for (line, r) in rows.iter().skip(usize::from(header)) {
            if r.len() != 2 {
                self.csv_error(
                    path,
                    *line,
                    format!("{} columns, expected 2", r.len()),
                    span,
                );
                return None;
            }
            match (number(r[0]), number(r[1])) {
                (Some(x), Some(y)) => {
                    axis.push(x);
                    values.push(y);
                }
                _ => {
                    self.csv_error(path, *line, "not a pair of numbers".into(), span);
                    return None;
                }
            }
        }
        Some(RawTable {
            axes: vec![axis],
            values,
            axis_spans: vec![span],
        })
    }
}
