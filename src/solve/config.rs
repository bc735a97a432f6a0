//! Solve configuration from the mission's `settings`, a solve step's `set` lines and the
//! command line's `--set key=value`: the SQP settings, the integrator, the transcription layout,
//! the verification tolerance and parameters fixed from the command line.
//!
//! Owns the non-`sqp.*` keys (`integrator.*`, `transcription.*`, `verify.*`, `mesh.*`); `sqp.*` keys are
//! passed to `SqpSettings::set`. Unknown keys are errors. Knows nothing of files or terminals.

use crate::ir::{self, Program};
use crate::settings::IntegratorMethod;
use crate::sqp::{HessianKind, SettingValue, SqpSettings};
use crate::transcribe::{IntegratorChoice, TranscribeOptions};

#[derive(Clone, Debug)]
pub struct SolveConfig {
    pub sqp: SqpSettings,
    /// `integrator.method` (default DOPRI5).
    pub method: IntegratorMethod,
    /// `integrator.rtol`; `None`: 1e-2 of `sqp.tolerance` (a changed step sequence moves the NLP
    /// functions by about the tolerance, so the integrator must be well below the KKT tolerance).
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
    pub max_steps: usize,
    pub rk4_steps: usize,
    /// `transcription.separable` (default true).
    pub separable: bool,
    /// `verify.tolerance` (default 1e-6): the largest violation a re-integrated trajectory may
    /// show, relative to each row's scale (see docs/transcription.md, "Verification").
    pub verify_tolerance: f64,
    /// Parameters fixed with `--set name=value` (SI).
    pub fixed_params: Vec<(usize, f64)>,
    /// `mesh.*`: the refinement after the solve (`solve::mesh`).
    pub mesh: MeshSettings,
}

/// The `mesh.*` keys.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshSettings {
    /// `mesh.refine`: default true for a mission with phases (`SolveConfig::from_program`).
    pub refine: bool,
    /// `mesh.tolerance`: each interval's error estimate relative to the states' nominals.
    pub tolerance: f64,
    /// `mesh.max_rounds`: refinement rounds after the first solve.
    pub max_rounds: usize,
    /// `mesh.max_nodes`: the most nodes of one phase.
    pub max_nodes: usize,
}

impl Default for MeshSettings {
    fn default() -> MeshSettings {
        MeshSettings {
            refine: false,
            tolerance: 1e-6,
            max_rounds: 10,
            max_nodes: 1000,
        }
    }
}

impl Default for SolveConfig {
    fn default() -> SolveConfig {
        SolveConfig {
            sqp: SqpSettings::default(),
            method: IntegratorMethod::Dopri5,
            rtol: None,
            atol: None,
            max_steps: 100_000,
            rk4_steps: 10,
            separable: true,
            verify_tolerance: 1e-6,
            fixed_params: Vec::new(),
            mesh: MeshSettings::default(),
        }
    }
}

fn as_sqp(value: &ir::SettingValue) -> SettingValue {
    match value {
        ir::SettingValue::Number(v) => SettingValue::Number(*v),
        ir::SettingValue::Str(s) => SettingValue::Text(s.clone()),
        ir::SettingValue::Bool(b) => SettingValue::Bool(*b),
    }
}

fn number(key: &str, value: &ir::SettingValue) -> Result<f64, String> {
    match value {
        ir::SettingValue::Number(v) if v.is_finite() && *v > 0.0 => Ok(*v),
        other => Err(format!("`{key}` needs a positive number, found {other:?}")),
    }
}

/// A whole number of at least `least`.
fn whole(key: &str, value: &ir::SettingValue, least: usize) -> Result<usize, String> {
    match value {
        ir::SettingValue::Number(v) if v.fract() == 0.0 && *v >= least as f64 && *v <= 1e9 => {
            Ok(*v as usize)
        }
        other => Err(format!(
            "`{key}` needs a whole number of at least {least}, found {other:?}"
        )),
    }
}

impl SolveConfig {
    pub fn set(&mut self, key: &str, value: &ir::SettingValue) -> Result<(), String> {
        if key.starts_with("sqp.") {
            return self.sqp.set(key, as_sqp(value)).map_err(|e| e.to_string());
        }
        match key {
            "integrator.method" => {
                let parsed = match value {
                    ir::SettingValue::Str(s) => IntegratorMethod::parse(s),
                    _ => None,
                };
                match parsed {
                    Some(m) => self.method = m,
                    None => {
                        return Err(format!(
                            "`integrator.method` is \"dopri5\" or \"rk4\", found {value:?}"
                        ))
                    }
                }
            }
            "integrator.rtol" => self.rtol = Some(number(key, value)?),
            "integrator.atol" => self.atol = Some(number(key, value)?),
            "integrator.max_steps" => self.max_steps = number(key, value)? as usize,
            "integrator.rk4_steps" => self.rk4_steps = number(key, value)? as usize,
            "transcription.separable" => match value {
                ir::SettingValue::Bool(b) => self.separable = *b,
                other => {
                    return Err(format!(
                        "`transcription.separable` is true or false, found {other:?}"
                    ))
                }
            },
            "verify.tolerance" => self.verify_tolerance = number(key, value)?,
            "mesh.refine" => match value {
                ir::SettingValue::Bool(b) => self.mesh.refine = *b,
                other => return Err(format!("`mesh.refine` is true or false, found {other:?}")),
            },
            "mesh.tolerance" => self.mesh.tolerance = number(key, value)?,
            "mesh.max_rounds" => self.mesh.max_rounds = whole(key, value, 0)?,
            "mesh.max_nodes" => self.mesh.max_nodes = whole(key, value, 2)?,
            _ => {
                return Err(format!(
                    "unknown setting `{key}` (see docs/solver.md for the keys)"
                ))
            }
        }
        Ok(())
    }

    /// The mission's `settings` block applied to the defaults. A mission with phases takes
    /// the shooting NLP's exact Hessian: with block SR1 (the generic NLP default) case 2 and
    /// single_d crept along their flat directions and ended `acceptable`; with the exact
    /// Hessian and the held rows of its augmentation every mission of models/ converges
    /// (docs/solver.md, "Classic missions"; docs/results.md). A problem without phases (an
    /// NLP written as a mission) keeps block SR1: on the Hock-Schittkowski and unbounded
    /// problems of tests/nlp the exact Hessian converged to another local minimum (HS061,
    /// -81.92 against -143.65) and ran unbounded problems to the iteration limit instead of
    /// `unbounded`.
    pub fn from_program(program: &Program) -> Result<SolveConfig, String> {
        let mut config = SolveConfig::default();
        if !program.phases.is_empty() {
            config.sqp.hessian = HessianKind::Exact;
            config.mesh.refine = true;
        }
        for s in &program.settings {
            config.set(&s.key, &s.value)?;
        }
        Ok(config)
    }

    /// A command-line `key=value`: a setting, or a mission parameter to fix (in SI).
    pub fn set_from_text(&mut self, program: &Program, text: &str) -> Result<(), String> {
        let Some((key, value)) = text.split_once('=') else {
            return Err(format!("`--set {text}`: expected key=value"));
        };
        let (key, value) = (key.trim(), value.trim());
        if let Some(k) = program.params.iter().position(|p| p.name == key) {
            // A plain number, in the parameter's declared unit (as everywhere in a mission).
            let unit = &program.params[k].unit;
            let v: f64 = value
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    let unit = if unit.text.is_empty() {
                        String::new()
                    } else {
                        format!(", in `{}`", unit.text)
                    };
                    format!("`--set {key}={value}`: a parameter needs a finite number{unit}")
                })?;
            self.fixed_params.retain(|(p, _)| *p != k);
            self.fixed_params.push((k, v * unit.factor));
            return Ok(());
        }
        let parsed = if value == "true" || value == "false" {
            ir::SettingValue::Bool(value == "true")
        } else if let Ok(v) = value.parse::<f64>() {
            if !v.is_finite() {
                return Err(format!("`--set {key}={value}`: the value must be finite"));
            }
            ir::SettingValue::Number(v)
        } else {
            ir::SettingValue::Str(value.trim_matches('"').to_string())
        };
        self.set(key, &parsed)
    }

    /// The transcription's options for a step that leaves out the constraints `without`.
    pub fn transcribe_options(&self, without: &[String]) -> TranscribeOptions {
        TranscribeOptions {
            separable: self.separable,
            without: without.to_vec(),
            fixed_params: self.fixed_params.clone(),
        }
    }

    /// The adaptive integrator's relative tolerance: the setting, or its default.
    pub fn integrator_rtol(&self) -> f64 {
        self.rtol.unwrap_or((1e-2 * self.sqp.tolerance).min(1e-8))
    }

    /// The integrator of the shooting intervals, from the settings.
    pub fn integrator(&self) -> IntegratorChoice {
        if self.method == IntegratorMethod::Rk4 {
            return IntegratorChoice::Rk4 {
                steps_per_interval: self.rk4_steps.max(1),
            };
        }
        let rtol = self.integrator_rtol();
        IntegratorChoice::Dopri5 {
            rtol,
            atol: self.atol.unwrap_or(rtol),
            max_steps: self.max_steps,
        }
    }
}
