//! Where a key is in a scenario file's text: the line and column of a byte offset, and the
//! span of a key path such as `robots[1].start[0]`.

use std::fmt;
use std::ops::Range;

use toml_edit::{ImDocument, Item, Table, Value};

/// A place in the file, both 1-based; the column counts characters, not bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LineColumn {
    pub line: usize,
    pub column: usize,
}

impl fmt::Display for LineColumn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}, column {}", self.line, self.column)
    }
}

/// The line and column of byte `offset` of `text` (an offset past the end, or inside a
/// character, counts as the next character).
pub(super) fn line_column(text: &str, offset: usize) -> LineColumn {
    let (mut line, mut column) = (1, 1);
    for (at, c) in text.char_indices() {
        if at >= offset {
            break;
        }
        if c == '\n' {
            line += 1;
            column = 1;
        } else {
            column += 1;
        }
    }
    LineColumn { line, column }
}

/// Where `path` (`table.key`, `array[i]`, as the errors name keys) is written in `text`:
/// its value if the parser kept the value's span, else its key. None for a key the file
/// leaves out (a default) or a path that is not a key.
pub(super) fn locate(text: &str, path: &str) -> Option<LineColumn> {
    let document = ImDocument::parse(text).ok()?;
    let mut node = Node::Item(document.as_item());
    let mut key_span = None;
    for segment in segments(path)? {
        node = match segment {
            Segment::Key(name) => {
                let (key, child) = node.child(name)?;
                key_span = key;
                child
            }
            Segment::Index(index) => {
                key_span = None;
                node.element(index)?
            }
        };
    }
    let span = node.span().or(key_span)?;
    Some(line_column(text, span.start))
}

enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

/// `robots[1].start[0]` as `robots`, 1, `start`, 0; None if it is not such a path.
fn segments(path: &str) -> Option<Vec<Segment<'_>>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if name.is_empty() {
            return None;
        }
        out.push(Segment::Key(name));
        while let Some(inner) = rest.strip_prefix('[') {
            let close = inner.find(']')?;
            out.push(Segment::Index(inner[..close].parse().ok()?));
            rest = &inner[close + 1..];
        }
        if !rest.is_empty() {
            return None;
        }
    }
    Some(out)
}

#[derive(Clone, Copy)]
enum Node<'a> {
    Item(&'a Item),
    Value(&'a Value),
    Table(&'a Table),
}

impl<'a> Node<'a> {
    fn child(self, name: &str) -> Option<(Option<Range<usize>>, Node<'a>)> {
        let (key, item) = match self {
            Node::Item(item) => item.as_table_like()?.get_key_value(name)?,
            Node::Value(Value::InlineTable(table)) => table.get_key_value(name)?,
            Node::Value(_) => return None,
            Node::Table(table) => table.get_key_value(name)?,
        };
        Some((key.span(), Node::Item(item)))
    }

    fn element(self, index: usize) -> Option<Node<'a>> {
        match self {
            Node::Item(Item::ArrayOfTables(tables)) => tables.get(index).map(Node::Table),
            Node::Item(Item::Value(Value::Array(array))) | Node::Value(Value::Array(array)) => {
                array.get(index).map(Node::Value)
            }
            _ => None,
        }
    }

    fn span(self) -> Option<Range<usize>> {
        match self {
            Node::Item(item) => item.span(),
            Node::Value(value) => value.span(),
            Node::Table(table) => table.span(),
        }
    }
}

/// The key path written on the line of `offset`, from the table headers above it: for a
/// parse error that has no path (a duplicate key, a number too large for any integer).
/// `arena.width` for a `width = …` line under `[arena]`, `robots[1].start` under the
/// second `[[robots]]`, the table's own path on a header line; `None` where the line holds
/// no key.
pub(super) fn key_at(text: &str, offset: usize) -> Option<String> {
    let target = line_column(text, offset).line;
    let mut table: Option<String> = None;
    let mut arrays = std::collections::BTreeMap::<String, usize>::new();
    for (number, line) in text.lines().enumerate().map(|(i, l)| (i + 1, l.trim())) {
        let header = if let Some(name) = line.strip_prefix("[[") {
            name.split("]]").next().map(|name| {
                let name = name.trim().to_owned();
                let count = arrays.entry(name.clone()).or_insert(0);
                *count += 1;
                format!("{name}[{}]", *count - 1)
            })
        } else if let Some(name) = line.strip_prefix('[') {
            name.split(']').next().map(|name| name.trim().to_owned())
        } else {
            None
        };
        if let Some(header) = header {
            table = Some(header).filter(|h| !h.is_empty() && !h.starts_with('['));
            if number == target {
                return table;
            }
            continue;
        }
        if number == target {
            let key = line.split('=').next()?.trim();
            let plain = !key.is_empty()
                && key
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
            if !plain || !line.contains('=') {
                return None;
            }
            return Some(match &table {
                Some(table) => format!("{table}.{key}"),
                None => key.to_owned(),
            });
        }
    }
    None
}
