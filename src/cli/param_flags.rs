//! The parameter table ([`crate::params::PARAMS`], [`crate::params::NUMERICS`])
//! as command-line flags: one `--kebab-name` per row, its help line, unit and
//! default taken from the row. No flag is listed by hand.
//!
//! Values are read as any `f64` spelling (`-1`, `-inf`, `nan`, `1e999`) so
//! that the range check, not the parser, refuses them and names the field.

use clap::{Arg, ArgAction, ArgMatches, Command, FromArgMatches};

use crate::params::{Numerics, ParamError, Params, NUMERICS, PARAMS};

/// `--freq-hz` style long name of a table row.
fn flag(name: &str) -> String {
    name.replace('_', "-")
}

fn number_arg(id: &'static str, value_name: &'static str, help: String, why: &str) -> Arg {
    let long_help = if why.is_empty() {
        help.clone()
    } else {
        format!("{help}\nThe range: {why}.")
    };
    Arg::new(id)
        .long(flag(id))
        .value_name(value_name)
        .help(help)
        .long_help(long_help)
        .action(ArgAction::Set)
        .allow_negative_numbers(true)
        .allow_hyphen_values(true)
        .value_parser(clap::value_parser!(f64))
}

/// The physical parameters given on the command line, in user units (Hz,
/// degrees, …), in table order; `None` where the flag was left out.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParamFlags {
    pub values: Vec<Option<f64>>,
}

impl ParamFlags {
    /// The value given for `name`, if any.
    pub fn given(&self, name: &str) -> Option<f64> {
        PARAMS
            .iter()
            .position(|d| d.name == name)
            .and_then(|i| self.values.get(i).copied().flatten())
    }

    /// Defaults overridden by the flags given, each checked against its
    /// range in the unit it was typed in. The hinge and the coefficient
    /// fits are left at their defaults; cross-field rules are the caller's
    /// (`Params::validate`).
    pub fn to_params(&self) -> Result<Params, ParamError> {
        let mut p = Params::default();
        for (d, v) in PARAMS.iter().zip(&self.values) {
            if let Some(v) = *v {
                d.check(v)?;
                d.set_user(&mut p, v);
            }
        }
        Ok(p)
    }
}

impl FromArgMatches for ParamFlags {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        let mut s = ParamFlags::default();
        s.update_from_arg_matches(m)?;
        Ok(s)
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        self.values.resize(PARAMS.len(), None);
        for (d, slot) in PARAMS.iter().zip(self.values.iter_mut()) {
            if let Some(v) = m.get_one::<f64>(d.name) {
                *slot = Some(*v);
            }
        }
        Ok(())
    }
}

impl clap::Args for ParamFlags {
    fn augment_args(cmd: Command) -> Command {
        PARAMS.iter().fold(cmd, |cmd, d| {
            cmd.arg(number_arg(d.name, d.value_name, d.help(), d.why))
        })
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        Self::augment_args(cmd)
    }
}

/// A numerical flag's value: a number, or `auto` (`None`) where the row
/// allows it (checked in [`NumericFlags::to_numerics`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NumericArg(pub Option<f64>);

/// The numerical settings a command starts from before its flags: the
/// table's defaults ([`TableDefaults`]) for every command that integrates
/// a result, others where a command measures something else (`bench`).
pub trait NumericDefaults {
    fn numerics() -> Numerics;
}

/// The table's defaults, [`Numerics::default`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TableDefaults;

impl NumericDefaults for TableDefaults {
    fn numerics() -> Numerics {
        Numerics::default()
    }
}

/// The numerical settings given on the command line (one flag per row of
/// [`NUMERICS`]); `None` where left out, which keeps `D`'s default (shown
/// in each flag's help).
#[derive(Clone, Debug, PartialEq)]
pub struct NumericFlags<D = TableDefaults> {
    pub values: Vec<Option<NumericArg>>,
    defaults: std::marker::PhantomData<D>,
}

impl<D> Default for NumericFlags<D> {
    fn default() -> Self {
        NumericFlags {
            values: Vec::new(),
            defaults: std::marker::PhantomData,
        }
    }
}

impl<D: NumericDefaults> NumericFlags<D> {
    /// `D`'s defaults overridden by the flags given, each range-checked,
    /// then the whole checked (the step budget).
    pub fn to_numerics(&self) -> Result<Numerics, ParamError> {
        let mut n = D::numerics();
        for (d, v) in NUMERICS.iter().zip(&self.values) {
            if let Some(NumericArg(v)) = *v {
                d.check_value(v)?;
                (d.set)(&mut n, v);
            }
        }
        n.validate()?;
        Ok(n)
    }
}

/// `auto` or a number (`auto` on a row without it fails the range check).
fn numeric_arg(s: &str) -> Result<NumericArg, String> {
    if s.trim() == "auto" {
        return Ok(NumericArg(None));
    }
    s.trim()
        .parse::<f64>()
        .map(|v| NumericArg(Some(v)))
        .map_err(|e| format!("{e} (a number, or auto where the flag takes it)"))
}

impl<D: NumericDefaults> FromArgMatches for NumericFlags<D> {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        let mut s = NumericFlags::default();
        s.update_from_arg_matches(m)?;
        Ok(s)
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        self.values.resize(NUMERICS.len(), None);
        for (d, slot) in NUMERICS.iter().zip(self.values.iter_mut()) {
            if let Some(v) = m.get_one::<NumericArg>(d.name) {
                *slot = Some(*v);
            }
        }
        Ok(())
    }
}

impl<D: NumericDefaults> clap::Args for NumericFlags<D> {
    fn augment_args(cmd: Command) -> Command {
        let defaults = D::numerics();
        NUMERICS.iter().fold(cmd, |cmd, d| {
            cmd.arg(
                number_arg(d.name, d.value_name, d.help_with((d.get)(&defaults)), d.why)
                    .value_parser(clap::builder::ValueParser::new(numeric_arg)),
            )
        })
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        Self::augment_args(cmd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct T {
        #[command(flatten)]
        p: ParamFlags,
        #[command(flatten)]
        n: NumericFlags,
    }

    #[test]
    fn every_row_is_a_flag_in_user_units() {
        let t = T::try_parse_from([
            "t",
            "--freq",
            "200",
            "--stop",
            "30",
            "--root-offset",
            "-2.5",
            "--steps",
            "64",
        ])
        .unwrap();
        let p = t.p.to_params().unwrap();
        assert_eq!(p.freq, 200.0 * 1e-3);
        assert_eq!(p.stop, 30f64.to_radians());
        assert_eq!(p.root_offset, -2.5);
        assert_eq!(p.kappa, Params::default().kappa);
        assert_eq!(
            t.n.to_numerics().unwrap().steps,
            crate::params::Steps::Fixed(64)
        );
        assert_eq!(t.p.given("stop"), Some(30.0));
        assert_eq!(t.p.given("kappa"), None);
        let cmd = <T as clap::CommandFactory>::command();
        for d in PARAMS {
            let long = flag(d.name);
            let arg = cmd
                .get_arguments()
                .find(|a| a.get_long() == Some(long.as_str()))
                .unwrap_or_else(|| panic!("no --{long}"));
            let help = arg.get_help().unwrap().to_string();
            assert!(
                help.contains(d.doc) && help.contains(&d.range.describe(&d.unit_text())),
                "{help}"
            );
        }
    }

    #[derive(Debug)]
    struct Fewer;
    impl NumericDefaults for Fewer {
        fn numerics() -> Numerics {
            Numerics {
                average: 2,
                ..Numerics::default()
            }
        }
    }

    #[derive(Debug, Parser)]
    struct WithOtherDefaults {
        #[command(flatten)]
        n: NumericFlags<Fewer>,
    }

    #[test]
    fn a_command_s_own_defaults_are_used_and_shown() {
        let t = WithOtherDefaults::try_parse_from(["t", "--steps", "64"]).unwrap();
        let n = t.n.to_numerics().unwrap();
        assert_eq!((n.steps, n.average), (crate::params::Steps::Fixed(64), 2));
        let t = WithOtherDefaults::try_parse_from(["t", "--average", "6"]).unwrap();
        assert_eq!(t.n.to_numerics().unwrap().average, 6);
        let cmd = <WithOtherDefaults as clap::CommandFactory>::command();
        let help = |long: &str| {
            cmd.get_arguments()
                .find(|a| a.get_long() == Some(long))
                .unwrap()
                .get_help()
                .unwrap()
                .to_string()
        };
        assert!(
            help("average").ends_with("[default: 2]"),
            "{}",
            help("average")
        );
        assert!(
            help("steps").ends_with("[default: auto]"),
            "{}",
            help("steps")
        );
    }

    #[test]
    fn minus_infinity_reaches_the_range_check() {
        let t = T::try_parse_from(["t", "--freq", "-inf"]).unwrap();
        let e = t.p.to_params().unwrap_err();
        assert_eq!(e.field, "freq");
        assert_eq!(e.value, "-inf Hz");
        assert!(e.allowed.contains("[0.1, 10000] Hz"), "{}", e.allowed);
    }
}
