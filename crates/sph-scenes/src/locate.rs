//! Finds where a field of a parsed scene was written, so that semantic errors (a negative
//! spacing, a block outside the domain) point at a line and column like syntax errors do.
//!
//! RON gives positions only for syntax and type errors, so this is a small token scanner over
//! the source: it skips comments and strings, tracks bracket depth, and walks a path of field
//! names and list indices from the top-level struct.

/// A line and column, both 1-based.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Position {
    /// Line, from 1.
    pub line: usize,
    /// Column (in characters), from 1.
    pub column: usize,
}

impl std::fmt::Display for Position {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Token<'a> {
    Ident(&'a str),
    /// An opening bracket; `true` for `[` (a list).
    Open(bool),
    Close,
    Colon,
    Comma,
    Other,
}

fn tokenize(source: &str) -> Vec<(Token<'_>, Position)> {
    let mut tokens = Vec::new();
    let chars: Vec<(usize, char)> = source.char_indices().collect();
    let (mut line, mut column) = (1, 1);
    let mut k = 0;
    let advance = |k: &mut usize, line: &mut usize, column: &mut usize| {
        if chars[*k].1 == '\n' {
            *line += 1;
            *column = 1;
        } else {
            *column += 1;
        }
        *k += 1;
    };
    while k < chars.len() {
        let (offset, c) = chars[k];
        let here = Position { line, column };
        let next = chars.get(k + 1).map(|&(_, c)| c);
        if c == '/' && next == Some('/') {
            while k < chars.len() && chars[k].1 != '\n' {
                advance(&mut k, &mut line, &mut column);
            }
        } else if c == '/' && next == Some('*') {
            advance(&mut k, &mut line, &mut column);
            advance(&mut k, &mut line, &mut column);
            while k < chars.len()
                && !(chars[k].1 == '*' && chars.get(k + 1).map(|&(_, c)| c) == Some('/'))
            {
                advance(&mut k, &mut line, &mut column);
            }
            for _ in 0..2 {
                if k < chars.len() {
                    advance(&mut k, &mut line, &mut column);
                }
            }
        } else if c == '"' {
            advance(&mut k, &mut line, &mut column);
            while k < chars.len() && chars[k].1 != '"' {
                if chars[k].1 == '\\' {
                    advance(&mut k, &mut line, &mut column);
                }
                if k < chars.len() {
                    advance(&mut k, &mut line, &mut column);
                }
            }
            if k < chars.len() {
                advance(&mut k, &mut line, &mut column);
            }
            tokens.push((Token::Other, here));
        } else if c.is_alphabetic() || c == '_' {
            let start = offset;
            while k < chars.len() && (chars[k].1.is_alphanumeric() || chars[k].1 == '_') {
                advance(&mut k, &mut line, &mut column);
            }
            let end = chars.get(k).map_or(source.len(), |&(o, _)| o);
            tokens.push((Token::Ident(&source[start..end]), here));
        } else {
            let token = match c {
                '[' => Token::Open(true),
                '(' | '{' => Token::Open(false),
                ')' | ']' | '}' => Token::Close,
                ':' => Token::Colon,
                ',' => Token::Comma,
                c if c.is_whitespace() => {
                    advance(&mut k, &mut line, &mut column);
                    continue;
                }
                _ => Token::Other,
            };
            tokens.push((token, here));
            advance(&mut k, &mut line, &mut column);
        }
    }
    tokens
}

/// Within the bracketed value opening at `open`, the token to report and the token where the
/// value of `segment` starts.
fn find_in(
    tokens: &[(Token<'_>, Position)],
    open: usize,
    segment: Segment<'_>,
) -> Option<(usize, usize)> {
    let mut depth = 0usize;
    let mut element = 0usize;
    for k in open..tokens.len() {
        match (&tokens[k].0, segment) {
            (Token::Open(_), _) => {
                depth += 1;
                if depth == 1 && segment == Segment::Index(0) && k + 1 < tokens.len() {
                    return Some((k + 1, k + 1));
                }
            }
            (Token::Close, _) => {
                depth = depth.checked_sub(1)?;
                if depth == 0 {
                    return None;
                }
            }
            (Token::Comma, Segment::Index(index)) if depth == 1 => {
                element += 1;
                if element == index && k + 1 < tokens.len() {
                    return Some((k + 1, k + 1));
                }
            }
            (Token::Ident(name), Segment::Field(field)) if depth == 1 && *name == field => {
                if matches!(tokens.get(k + 1), Some((Token::Colon, _))) {
                    return Some((k, k + 2));
                }
            }
            _ => {}
        }
    }
    None
}

/// One step of a path into the scene: a struct field or a list element.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Segment<'a> {
    /// A named field.
    Field(&'a str),
    /// The n-th element (from 0) of a list.
    Index(usize),
}

/// The position of the value at `path` (of the field name, for a field), or of the deepest
/// prefix of it that could be found; `None` if not even the first step is found.
pub fn locate(source: &str, path: &[Segment<'_>]) -> Option<Position> {
    let tokens = tokenize(source);
    // The value we are inside starts at `cursor` (its opening bracket, or the top-level struct).
    let mut cursor = tokens
        .iter()
        .position(|(t, _)| matches!(t, Token::Open(_)))?;
    let mut found = None;
    for segment in path {
        if !matches!(tokens.get(cursor), Some((Token::Open(_), _))) {
            // An unbracketed start, e.g. an enum variant name like `Tait(`: go to its bracket.
            cursor = tokens[cursor..]
                .iter()
                .position(|(t, _)| matches!(t, Token::Open(_)))?
                + cursor;
        }
        if matches!(segment, Segment::Field(_)) {
            // `Some((...))` and similar wrappers: a struct is the innermost of directly nested brackets.
            while matches!(tokens.get(cursor + 1), Some((Token::Open(_), _))) {
                cursor += 1;
            }
        }
        let (at, value) = find_in(&tokens, cursor, *segment)?;
        found = Some(tokens[at].1);
        cursor = value;
        if let (Some((Token::Ident(_), _)), Some((Token::Open(_), _))) =
            (tokens.get(cursor), tokens.get(cursor + 1))
        {
            cursor += 1; // `Some(` or an enum variant with fields
        }
    }
    found
}

/// The field path (`fluid[0].min`, `particles.spacing`) of the value written at `at`: the
/// innermost field whose value, or list element, contains that position; empty at the top level.
/// Used to name the field in RON's own errors (a wrong type, an unknown field).
pub(crate) fn path_at(source: &str, at: Position) -> String {
    struct Frame<'a> {
        list: bool,
        field: Option<&'a str>,
        index: usize,
    }
    let tokens = tokenize(source);
    let mut stack: Vec<Frame<'_>> = Vec::new();
    for (k, (token, position)) in tokens.iter().enumerate() {
        if (position.line, position.column) > (at.line, at.column) {
            break;
        }
        match token {
            Token::Open(list) => stack.push(Frame {
                list: *list,
                field: None,
                index: 0,
            }),
            // A position on the closing bracket itself (a missing field) is still inside.
            Token::Close if (position.line, position.column) < (at.line, at.column) => {
                stack.pop();
            }
            Token::Comma => {
                if let Some(frame) = stack.last_mut() {
                    frame.index += 1;
                    frame.field = None;
                }
            }
            Token::Ident(name) if matches!(tokens.get(k + 1), Some((Token::Colon, _))) => {
                if let Some(frame) = stack.last_mut() {
                    frame.field = Some(name);
                }
            }
            _ => {}
        }
    }
    let mut path = String::new();
    for frame in &stack {
        if frame.list {
            path.push_str(&format!("[{}]", frame.index));
        }
        if let Some(field) = frame.field {
            if !path.is_empty() {
                path.push('.');
            }
            path.push_str(field);
        }
    }
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    const SOURCE: &str = r#"// a comment with fluid: inside
Scene(
    name: "a (tricky) name: fluid",
    fluid: [
        (min: (0, 0, 0), counts: (2, 2, 2)),
        /* second */ (min: (1, 1, 1),
         max: (2, 2, 2)),
    ],
    particles: Some((spacing: -1.0)),
    material: (eos: Tait(stiffness: 5)),
)"#;

    #[test]
    fn finds_fields_and_list_elements() {
        use Segment::*;
        assert_eq!(
            locate(SOURCE, &[Field("fluid")]),
            Some(Position { line: 4, column: 5 })
        );
        assert_eq!(
            locate(SOURCE, &[Field("fluid"), Index(0)]),
            Some(Position { line: 5, column: 9 })
        );
        assert_eq!(
            locate(SOURCE, &[Field("fluid"), Index(1), Field("max")]),
            Some(Position {
                line: 7,
                column: 10
            })
        );
        assert_eq!(
            locate(SOURCE, &[Field("particles"), Field("spacing")]),
            Some(Position {
                line: 9,
                column: 22
            })
        );
        assert_eq!(
            locate(
                SOURCE,
                &[Field("material"), Field("eos"), Field("stiffness")]
            ),
            Some(Position {
                line: 10,
                column: 26
            })
        );
        assert_eq!(locate(SOURCE, &[Field("missing")]), None);
    }

    #[test]
    fn names_the_field_at_a_position() {
        let at = |line, column| path_at(SOURCE, Position { line, column });
        assert_eq!(at(3, 11), "name");
        assert_eq!(at(5, 16), "fluid[0].min");
        assert_eq!(at(7, 16), "fluid[1].max");
        assert_eq!(at(9, 30), "particles.spacing");
        assert_eq!(at(10, 37), "material.eos.stiffness");
        assert_eq!(at(1, 1), "");
    }
}
