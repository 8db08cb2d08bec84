//! The text of a data file (an FRF, loops, a reference table) before its parser reads it:
//! one line convention, whatever the instrument wrote. Used by every parser of data files.

use std::borrow::Cow;

/// `text` with every line ending as `\n` — `\r\n` (Windows), a lone `\r` (classic Mac
/// OS, some instruments) and `\n` alike — and every line that holds only white space made
/// empty (parsers skip empty lines). The line count is unchanged, so a parser's line
/// numbers are those of the user's file.
pub fn normalised(text: &str) -> Cow<'_, str> {
    let needs = text.contains('\r')
        || text
            .split('\n')
            .any(|l| !l.is_empty() && l.trim().is_empty());
    if !needs {
        return Cow::Borrowed(text);
    }
    let unified = text.replace("\r\n", "\n").replace('\r', "\n");
    let lines: Vec<&str> = unified
        .split('\n')
        .map(|l| if l.trim().is_empty() { "" } else { l })
        .collect();
    Cow::Owned(lines.join("\n"))
}

/// At most [`CLIP_CHARS`] characters of `s` (a line or a field echoed in an error
/// message), with `…` and the total length when cut.
pub fn clip(s: &str) -> String {
    let n = s.chars().count();
    if n <= CLIP_CHARS {
        s.to_string()
    } else {
        let head: String = s.chars().take(CLIP_CHARS).collect();
        format!("{head}… ({n} characters)")
    }
}

/// Characters of a line or field an error message echoes ([`clip`]).
pub const CLIP_CHARS: usize = 60;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_line_ending_becomes_a_newline_and_blank_lines_empty() {
        assert_eq!(normalised("a\r\nb\rc\n  \t\nd"), "a\nb\nc\n\nd");
        assert!(matches!(normalised("a\nb\n"), Cow::Borrowed(_)));
        assert_eq!(normalised("a\r\rb").split('\n').count(), 3);
    }

    #[test]
    fn a_long_line_is_clipped_with_its_length() {
        let long = "x".repeat(100);
        let c = clip(&long);
        assert!(c.starts_with(&"x".repeat(CLIP_CHARS)) && c.ends_with("(100 characters)"));
        assert_eq!(clip("short"), "short");
    }
}
