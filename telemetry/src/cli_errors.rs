//! Command-line errors as one line: clap's message without its usage and tips, with the
//! flag's allowed range where clap refused a value.

/// A command-line error as one line: clap's first paragraph (a list of missing arguments
/// runs over several lines), without its `error: ` label, with a pointer to `--help`.
pub fn one_line(error: &clap::Error) -> String {
    one_line_with_range(error, |_| None)
}

/// As [`one_line`], and when clap refused a flag's value (not a number, say, or a negative
/// number for a count), it adds the flag's allowed range from `range_of` (given the
/// flag's long name, `--id`): every bad value is then told what is allowed.
pub fn one_line_with_range(
    error: &clap::Error,
    range_of: impl Fn(&str) -> Option<String>,
) -> String {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    let text = error.render().to_string();
    let first = text.trim_start().split("\n\n").next().unwrap_or("");
    let line = first.split_whitespace().collect::<Vec<_>>().join(" ");
    let line = line.trim_start_matches("error: ");
    let about_a_value = matches!(
        error.kind(),
        ErrorKind::InvalidValue | ErrorKind::ValueValidation
    );
    let flag = match error.get(ContextKind::InvalidArg) {
        Some(ContextValue::String(arg)) if about_a_value => {
            arg.split([' ', '=']).next().map(str::to_owned)
        }
        _ => None,
    };
    match flag.and_then(|flag| range_of(&flag)) {
        Some(range) => format!("{line}; the allowed range is {range} (see --help)"),
        None => format!("{line} (see --help)"),
    }
}

/// The text of an allowed range, as `protocol::bounds` writes it: `[min, max]`.
pub fn range_text<T: std::fmt::Display>(range: &std::ops::RangeInclusive<T>) -> String {
    format!("[{}, {}]", range.start(), range.end())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[arg(long)]
        count: u32,
        #[arg(long)]
        name: String,
    }

    #[test]
    fn a_clap_error_is_one_line_without_its_label() {
        let error = Cli::try_parse_from(["x", "--count", "many", "--name", "a"]).unwrap_err();
        let line = one_line(&error);
        assert!(!line.contains('\n'), "{line}");
        assert!(
            line.starts_with("invalid value 'many' for '--count <COUNT>'"),
            "{line}"
        );
        assert!(line.ends_with("(see --help)"), "{line}");
        let missing = one_line(&Cli::try_parse_from(["x"]).unwrap_err());
        assert!(
            !missing.contains('\n') && missing.contains("--count"),
            "{missing}"
        );
        let ranged = one_line_with_range(&error, |flag| {
            (flag == "--count").then(|| range_text(&(1..=5)))
        });
        assert!(
            ranged.ends_with("; the allowed range is [1, 5] (see --help)"),
            "{ranged}"
        );
    }
}
