//! Line and token scanning with 1-based line/column positions, shared by the
//! text parsers. Handles LF, CRLF and lone CR line ends, tabs and trailing blanks.

use crate::error::{Error, Format, ParseError, Result};

/// One whitespace-separated token and where it starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Token<'a> {
    /// The token text.
    pub text: &'a str,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (characters).
    pub column: usize,
}

/// One line of input, without its line terminator.
#[derive(Debug, Clone, Copy)]
pub struct Line<'a> {
    /// The line text (may contain trailing blanks).
    pub text: &'a str,
    /// 1-based line number.
    pub number: usize,
}

impl<'a> Line<'a> {
    /// The whitespace-separated tokens of the line with their columns.
    pub fn tokens(&self) -> impl Iterator<Item = Token<'a>> + 'a {
        let number = self.number;
        let text = self.text;
        let mut col = 0usize; // characters consumed so far
        let mut rest = text;
        std::iter::from_fn(move || {
            // Skip whitespace, counting characters for the column.
            let trimmed = rest.trim_start();
            col += rest[..rest.len() - trimmed.len()].chars().count();
            rest = trimmed;
            if rest.is_empty() {
                return None;
            }
            let end = rest.find(char::is_whitespace).unwrap_or(rest.len());
            let tok = &rest[..end];
            let start_col = col + 1;
            col += tok.chars().count();
            rest = &rest[end..];
            Some(Token {
                text: tok,
                line: number,
                column: start_col,
            })
        })
    }

    /// True when the line holds only whitespace.
    pub fn is_blank(&self) -> bool {
        self.text.trim().is_empty()
    }

    /// Column of the first non-blank character (1-based), or 1.
    pub fn first_column(&self) -> usize {
        let t = self.text.trim_start();
        self.text[..self.text.len() - t.len()].chars().count() + 1
    }
}

/// Splits text into lines, accepting LF, CRLF and CR terminators.
pub fn lines(text: &str) -> impl Iterator<Item = Line<'_>> {
    let mut rest = text;
    let mut number = 0usize;
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        number += 1;
        let (line, next) = match rest.find(['\n', '\r']) {
            Some(i) => {
                let skip = if rest[i..].starts_with("\r\n") { 2 } else { 1 };
                (&rest[..i], &rest[i + skip..])
            }
            None => (rest, ""),
        };
        rest = next;
        Some(Line { text: line, number })
    })
}

/// Decodes bytes as UTF-8, reporting the line and column of the first bad byte.
pub fn decode_utf8(bytes: &[u8], format: Format) -> Result<&str> {
    match std::str::from_utf8(bytes) {
        Ok(s) => Ok(s),
        Err(e) => {
            let good = &bytes[..e.valid_up_to()];
            // The valid prefix is UTF-8 by construction.
            let prefix = std::str::from_utf8(good).unwrap_or("");
            let line = prefix.matches('\n').count() + 1;
            let last = prefix.rsplit('\n').next().unwrap_or("");
            Err(parse_error(
                format,
                line,
                last.chars().count() + 1,
                "invalid UTF-8 byte",
            ))
        }
    }
}

/// Builds a parse error.
pub fn parse_error(
    format: Format,
    line: usize,
    column: usize,
    message: impl Into<String>,
) -> Error {
    Error::Parse(Box::new(ParseError {
        format,
        path: None,
        line,
        column,
        message: message.into(),
    }))
}

/// Builds a parse error located at a token.
pub fn token_error(format: Format, tok: &Token<'_>, message: impl Into<String>) -> Error {
    parse_error(format, tok.line, tok.column, message)
}

/// Parses a finite f64 from a token (accepts forms like `.5`, `1e-016`).
pub fn parse_f64(format: Format, tok: &Token<'_>) -> Result<f64> {
    match tok.text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(token_error(
            format,
            tok,
            format!("non-finite number `{}`", tok.text),
        )),
        Err(_) => Err(token_error(
            format,
            tok,
            format!("expected a number, found `{}`", tok.text),
        )),
    }
}

/// Formats an f64 with the shortest text that parses back to the same value.
pub fn fmt_f64(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && !(1e-4..1e16).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_and_line_ends() {
        let text = "a  bc\r\n\tx y \rlast";
        let ls: Vec<_> = lines(text).collect();
        assert_eq!(ls.len(), 3);
        let t: Vec<_> = ls[0].tokens().collect();
        assert_eq!((t[1].text, t[1].line, t[1].column), ("bc", 1, 4));
        let t: Vec<_> = ls[1].tokens().collect();
        assert_eq!((t[0].text, t[0].column), ("x", 2));
        assert_eq!(ls[2].text, "last");
    }

    #[test]
    fn shortest_round_trip() {
        for x in [
            0.0,
            -0.0,
            1.0,
            0.1,
            -17.3198,
            7.62852e-16,
            1e300,
            123456.789,
            3e-5,
        ] {
            let s = fmt_f64(x);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
        }
        assert_eq!(fmt_f64(2.0), "2");
        assert_eq!(fmt_f64(7.62852e-16), "7.62852e-16");
    }

    #[test]
    fn bad_utf8_located() {
        let e = decode_utf8(b"ab\ncd\xff", Format::Bvh).unwrap_err();
        let p = e.parse_error().unwrap();
        assert_eq!((p.line, p.column), (2, 3));
    }
}
