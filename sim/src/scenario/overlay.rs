//! Parameter structs overridden field by field from RON files: the defaults, then each layer
//! (a parameter file, the scenario's inline fields) in turn, each field remembering where its
//! value came from (docs/formats.md "Parameters").
//!
//! Works on any struct that serde serializes and deserializes: the defaults are written as RON
//! text and read back as a tree of named fields; a layer's tree replaces the values it names
//! (a struct of named fields merges field by field, anything else replaces the whole value);
//! the merged tree is written as RON, one value per line, and deserialized. A field the
//! defaults lack is an unknown field; a value of the wrong type is the deserializer's error,
//! put back at the file, line and column where the value was written. A new field of a
//! parameter struct needs nothing here.

use std::fmt;
use std::path::{Path, PathBuf};

use ron::value::RawValue;
use serde::de::{Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};

use crate::error::{LoadError, nearest_name, ron_reason};

/// Where an effective parameter value came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Origin {
    /// The parameter struct's `Default` (its doc comments give the source of each number).
    Default,
    /// A parameter file that the scenario names.
    File(Place),
    /// The scenario file itself.
    Scenario(Place),
}

/// A value's place in a file, 1-based line and column (characters).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Place {
    /// The file.
    pub path: PathBuf,
    /// Line.
    pub line: usize,
    /// Column.
    pub column: usize,
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::Default => f.write_str("default"),
            Origin::File(p) => write!(f, "file {}:{}:{}", p.path.display(), p.line, p.column),
            Origin::Scenario(p) => {
                write!(f, "scenario {}:{}:{}", p.path.display(), p.line, p.column)
            }
        }
    }
}

/// One effective parameter: its field path as the scenario writes it
/// (`sensors.uwb.sigma_los_m`), its value as RON text, and where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// Field path, e.g. `sensors.uwb.sigma_los_m`.
    pub field: String,
    /// The effective value, as RON writes it.
    pub value: String,
    /// Where it came from.
    pub origin: Origin,
}

/// RON options of every file here: optional values are written plainly (as in
/// [`crate::error::parse_ron`]).
fn options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// The value `text` (a RON value as written) as a `T`, or the parser's reason.
pub(crate) fn read_value<T: for<'de> Deserialize<'de>>(text: &str) -> Result<T, String> {
    options().from_str(text).map_err(|e| ron_reason(&e.code))
}

/// A RON value as written: its text (borrowed from the file) and, when it is a struct of named
/// fields `(a: .., b: ..)`, those fields.
#[derive(Debug)]
pub(crate) struct Node<'a> {
    /// The value's text.
    pub text: &'a str,
    /// `(name, value)` of each named field, in file order; `None` for any other value.
    pub fields: Option<Vec<(&'a str, Node<'a>)>>,
}

/// The named fields of a struct-like value, keys and values borrowed from the text.
struct Fields<'a>(Vec<(&'a str, &'a RawValue)>);

impl<'de: 'a, 'a> Deserialize<'de> for Fields<'a> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct FieldsVisitor;
        impl<'de> Visitor<'de> for FieldsVisitor {
            type Value = Fields<'de>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a struct of named fields")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut fields = Vec::new();
                while let Some(key) = map.next_key::<&'de str>()? {
                    fields.push((key, map.next_value::<&'de RawValue>()?));
                }
                Ok(Fields(fields))
            }
        }
        deserializer.deserialize_struct("", &[], FieldsVisitor)
    }
}

impl<'a> Node<'a> {
    /// The tree of `text`, a RON value that has parsed (so its syntax is sound).
    pub fn parse(text: &'a str) -> Self {
        let fields = options().from_str::<Fields<'a>>(text).ok().map(|f| {
            f.0.into_iter()
                .map(|(key, raw)| (key, Node::parse(raw.get_ron())))
                .collect()
        });
        Self { text, fields }
    }

    /// The first field given twice in this tree (below the path `at`): its key, a slice of
    /// the text, and its path.
    pub fn duplicate(&self, at: &str) -> Option<(&'a str, String)> {
        let fields = self.fields.as_ref()?;
        fields.iter().enumerate().find_map(|(i, (key, node))| {
            let path = join(at, key);
            if fields[..i].iter().any(|(k, _)| k == key) {
                Some((*key, path))
            } else {
                node.duplicate(&path)
            }
        })
    }

    /// Removes the field `name` (the last one, should it be given twice) and returns it.
    pub fn take(&mut self, name: &str) -> Option<Node<'a>> {
        let fields = self.fields.as_mut()?;
        let i = fields.iter().rposition(|(k, _)| *k == name)?;
        Some(fields.remove(i).1)
    }
}

/// A file whose values override the defaults: its text, its tree, and how its field paths
/// and errors read.
pub(crate) struct Layer<'a> {
    /// The file the layer's text is in.
    pub path: &'a Path,
    /// The file's whole text (the tree's slices point into it).
    pub text: &'a str,
    /// The layer's values.
    pub node: Node<'a>,
    /// What the file calls the tree's root: `"sensors"` or `"fusion"` in a scenario, `""`
    /// in a parameter file.
    pub root: &'a str,
    /// A parameter file named by a scenario: the scenario and its field naming the file, for
    /// errors that name both.
    pub named_by: Option<(&'a Path, &'a str)>,
}

impl Layer<'_> {
    /// The place of `slice` (a part of the layer's text) in the file.
    fn place(&self, slice: &str) -> Place {
        let start = slice
            .as_ptr()
            .addr()
            .checked_sub(self.text.as_ptr().addr())
            .filter(|&s| s <= self.text.len())
            .unwrap_or(0);
        let before = self.text.get(..start).unwrap_or("");
        Place {
            path: self.path.to_path_buf(),
            line: 1 + before.matches('\n').count(),
            column: 1 + before.chars().rev().take_while(|&c| c != '\n').count(),
        }
    }

    /// Where a value of this layer came from.
    fn origin(&self, slice: &str) -> Origin {
        match self.named_by {
            Some(_) => Origin::File(self.place(slice)),
            None => Origin::Scenario(self.place(slice)),
        }
    }

    /// An error at `slice` about `field` (relative to the root), naming the scenario too when
    /// the layer is a parameter file.
    pub fn error(&self, slice: &str, field: &str, message: impl fmt::Display) -> LoadError {
        let place = self.place(slice);
        let inner = LoadError::Parse {
            path: place.path,
            line: place.line,
            column: place.column,
            message: format!("field `{}`: {message}", join(self.root, field)),
        };
        self.wrap(inner)
    }

    /// `inner` (an error in this layer's file), inside the scenario that names the file.
    pub fn wrap(&self, inner: LoadError) -> LoadError {
        match self.named_by {
            Some((scenario, field)) => LoadError::Inside {
                path: scenario.to_path_buf(),
                field: field.to_owned(),
                inner: Box::new(inner),
            },
            None => inner,
        }
    }
}

/// The merged tree: a struct's fields, or a value with the layer that set it.
enum Merged<'a> {
    Fields(Vec<(&'a str, Merged<'a>)>),
    Value {
        text: &'a str,
        /// Index of the layer that set it; `None`: the default.
        layer: Option<usize>,
    },
}

impl<'a> Merged<'a> {
    fn of_default(node: Node<'a>) -> Self {
        match node.fields {
            Some(fields) => Merged::Fields(
                fields
                    .into_iter()
                    .map(|(k, n)| (k, Merged::of_default(n)))
                    .collect(),
            ),
            None => Merged::Value {
                text: node.text,
                layer: None,
            },
        }
    }

    /// Lays `node` of layer `index` over this value (`field`: its path, for errors).
    fn apply(
        &mut self,
        node: &Node<'a>,
        field: &str,
        index: usize,
        layer: &Layer<'_>,
    ) -> Result<(), LoadError> {
        match (&mut *self, &node.fields) {
            (Merged::Fields(slots), Some(fields)) => {
                for (i, (key, value)) in fields.iter().enumerate() {
                    let path = join(field, key);
                    if fields[..i].iter().any(|(k, _)| k == key) {
                        return Err(layer.error(key, &path, "given twice"));
                    }
                    let Some((_, slot)) = slots.iter_mut().find(|(k, _)| k == key) else {
                        let known: Vec<String> =
                            slots.iter().map(|(k, _)| format!("`{k}`")).collect();
                        let near = nearest_name(key, slots.iter().map(|(k, _)| *k))
                            .map_or_else(String::new, |n| format!(" (did you mean `{n}`?)"));
                        return Err(layer.error(
                            key,
                            &path,
                            format_args!("unknown field{near}; allowed: {}", known.join(", ")),
                        ));
                    };
                    slot.apply(value, &path, index, layer)?;
                }
            }
            _ => {
                *self = Merged::Value {
                    text: node.text,
                    layer: Some(index),
                };
            }
        }
        Ok(())
    }

    /// Writes the tree as RON, one value per line; `values` gets each value's field path,
    /// layer and line range in `out`.
    fn write<'m>(&'m self, field: &str, out: &mut String, values: &mut Vec<Written<'m>>) {
        match self {
            Merged::Fields(fields) => {
                out.push_str("(\n");
                for (key, value) in fields {
                    out.push_str(key);
                    out.push_str(": ");
                    value.write(&join(field, key), out, values);
                    out.push_str(",\n");
                }
                out.push(')');
            }
            Merged::Value { text, layer } => {
                let first = 1 + out.matches('\n').count();
                out.push_str(text);
                out.push('\n');
                values.push(Written {
                    field: field.to_owned(),
                    text,
                    layer: *layer,
                    lines: first..=first + text.matches('\n').count(),
                });
            }
        }
    }
}

/// A value as written into the merged text.
struct Written<'m> {
    field: String,
    text: &'m str,
    layer: Option<usize>,
    lines: std::ops::RangeInclusive<usize>,
}

/// `field.key`, or whichever of the two is not empty.
fn join(field: &str, key: &str) -> String {
    if key.is_empty() {
        field.to_owned()
    } else if field.is_empty() {
        key.to_owned()
    } else {
        format!("{field}.{key}")
    }
}

/// A parameter that failed its struct's checks: its field path from the root (`uwb.quantum_m`),
/// its value and what is allowed.
pub(crate) struct Rejected {
    pub field: String,
    pub value: String,
    pub allowed: String,
}

/// `base` with `layers` laid over it in order, checked by `validate`; the effective value and
/// every field's [`Setting`] (field paths under `root`, e.g. `"sensors"`). Errors name the
/// layer's file, line, column and field.
pub(crate) fn overlay<T>(
    base: &T,
    root: &str,
    layers: &[Layer<'_>],
    validate: impl Fn(&T) -> Result<(), Rejected>,
    scenario: &Path,
) -> Result<(T, Vec<Setting>), LoadError>
where
    T: Serialize + for<'de> Deserialize<'de>,
{
    let write = |value: &T| {
        ron::to_string(value).map_err(|e| LoadError::Invalid {
            path: scenario.to_path_buf(),
            line: None,
            field: root.to_owned(),
            value: e.to_string(),
            allowed: "a value RON can write".to_owned(),
        })
    };
    let base_text = write(base)?;
    let mut merged = Merged::of_default(Node::parse(&base_text));
    for (index, layer) in layers.iter().enumerate() {
        merged.apply(&layer.node, "", index, layer)?;
    }
    let mut text = String::new();
    let mut values = Vec::new();
    merged.write("", &mut text, &mut values);
    let value: T = options().from_str(&text).map_err(|e| {
        let line = e.span.start.line;
        let culprit = values
            .iter()
            .filter(|v| v.layer.is_some())
            .find(|v| v.lines.contains(&line))
            .or_else(|| values.iter().rev().find(|v| *v.lines.start() <= line));
        match culprit {
            Some(Written {
                field,
                text,
                layer: Some(i),
                ..
            }) => layers[*i].error(
                text,
                field,
                format_args!("value {text}: {}", ron_reason(&e.code)),
            ),
            _ => LoadError::Invalid {
                path: scenario.to_path_buf(),
                line: None,
                field: root.to_owned(),
                value: text.clone(),
                allowed: ron_reason(&e.code),
            },
        }
    })?;
    if let Err(r) = validate(&value) {
        let message = format!("value {}: allowed: {}", r.value, r.allowed);
        return Err(
            match values
                .iter()
                .find(|v| v.field == r.field && v.layer.is_some())
            {
                Some(Written {
                    text,
                    layer: Some(i),
                    ..
                }) => layers[*i].error(text, &r.field, message),
                _ => LoadError::Invalid {
                    path: scenario.to_path_buf(),
                    line: None,
                    field: join(root, &r.field),
                    value: r.value,
                    allowed: r.allowed,
                },
            },
        );
    }
    // The effective values as RON writes them, each with the origin of its field.
    let effective_text = write(&value)?;
    let mut effective = Vec::new();
    let effective_tree = Merged::of_default(Node::parse(&effective_text));
    effective_tree.write("", &mut String::new(), &mut effective);
    let settings = effective
        .iter()
        .map(|v| Setting {
            field: join(root, &v.field),
            value: v.text.to_owned(),
            origin: values
                .iter()
                .find(|w| w.field == v.field)
                .and_then(|w| Some((w.layer?, w.text)))
                .map_or(Origin::Default, |(i, text)| layers[i].origin(text)),
        })
        .collect();
    Ok((value, settings))
}
