//! Reading one numeric field out of any ROS 2 message, with nothing but the ros2msg schema text
//! stored in the recording: so `replay` can take its road from a rig's topic of whatever type
//! (`std_msgs/msg/Float64` `data`, `geometry_msgs/msg/PointStamped` `point.z`, ...).
//!
//! The walk follows CDR (XCDR1, plain final types): primitives aligned to their size from the
//! start of the payload, strings as a uint32 length (with the NUL) and bytes, sequences as a
//! uint32 count and elements, fixed arrays as elements only.

use std::collections::HashMap;

/// What can go wrong reading a schema or a field: each variant carries the text it is about.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LayoutError {
    /// A schema line is not `type name`.
    #[error("cannot read the schema line {line:?}")]
    Line {
        /// The line as written.
        line: String,
    },
    /// A number inside a type's brackets is not a number.
    #[error("cannot read the {what} in {line:?}")]
    Bound {
        /// Which number: "sequence bound", "array size" or "string bound".
        what: &'static str,
        /// The line as written.
        line: String,
    },
    /// A dependency section does not start with `MSG: pkg/msg/Type`.
    #[error("schema section without MSG: line: {first:?}")]
    Section {
        /// The section's first line.
        first: String,
    },
    /// The schema uses a type it does not define.
    #[error("the schema lacks the definition of {type_name}")]
    Undefined {
        /// The type.
        type_name: String,
    },
    /// No field of that name in the message at that point of the path.
    #[error("no field {field:?} (fields: {})", .fields.join(", "))]
    NoField {
        /// The name looked for.
        field: String,
        /// The fields there are.
        fields: Vec<String>,
    },
    /// The message holds no field at the path.
    #[error("no field {path:?}")]
    NoPath {
        /// The dot-separated path.
        path: String,
    },
    /// The field is an array or a sequence.
    #[error("field {field:?} is an array")]
    Array {
        /// The field.
        field: String,
    },
    /// The field is a message, where a number was asked for.
    #[error("field {field:?} is a message, not a number")]
    Message {
        /// The field.
        field: String,
    },
    /// The field is neither a number nor a message on the path.
    #[error("field {field:?} is not a number")]
    NotANumber {
        /// The field.
        field: String,
    },
    /// The field path is empty.
    #[error("empty field path {path:?}")]
    EmptyPath {
        /// The path.
        path: String,
    },
    /// The message is shorter than its 4-byte CDR header.
    #[error("message shorter than its CDR header")]
    NoHeader,
    /// The message ends before the field.
    #[error("the message ends before the field")]
    Truncated,
}

/// A field's type.
#[derive(Debug, Clone, PartialEq)]
enum FieldType {
    Primitive(&'static str, usize),
    String,
    WString,
    Message(String),
}

#[derive(Debug, Clone, PartialEq)]
enum Arity {
    One,
    Fixed(usize),
    /// A sequence, with its bound if it has one.
    Sequence(Option<usize>),
}

#[derive(Debug, Clone, PartialEq)]
struct Field {
    name: String,
    ty: FieldType,
    arity: Arity,
    /// The bound of a bounded string (`string<=N`), else 0.
    string_capacity: usize,
}

/// The definitions of a ros2msg schema: the top type and every dependency.
#[derive(Debug, Clone)]
pub struct MessageLayout {
    top: Vec<Field>,
    types: HashMap<String, Vec<Field>>,
}

fn primitive(name: &str) -> Option<(&'static str, usize)> {
    Some(match name {
        "bool" => ("bool", 1),
        "byte" | "octet" => ("byte", 1),
        "char" | "uint8" => ("uint8", 1),
        "int8" => ("int8", 1),
        "int16" => ("int16", 2),
        "uint16" => ("uint16", 2),
        "int32" => ("int32", 4),
        "uint32" => ("uint32", 4),
        "int64" => ("int64", 8),
        "uint64" => ("uint64", 8),
        "float32" => ("float32", 4),
        "float64" => ("float64", 8),
        _ => return None,
    })
}

fn parse_fields(text: &str, package: &str) -> Result<Vec<Field>, LayoutError> {
    let mut fields = Vec::new();
    for raw in text.lines() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let (Some(type_text), Some(name)) = (parts.next(), parts.next()) else {
            return Err(LayoutError::Line {
                line: raw.to_string(),
            });
        };
        if name.contains('=') || parts.clone().next().is_some_and(|p| p.starts_with('=')) {
            continue; // a constant
        }
        let (base, arity) = match type_text.find('[') {
            None => (type_text, Arity::One),
            Some(i) => {
                let inner = &type_text[i + 1..type_text.len() - 1];
                let arity = if inner.is_empty() {
                    Arity::Sequence(None)
                } else if let Some(bound) = inner.strip_prefix("<=") {
                    Arity::Sequence(Some(
                        bound
                            .parse()
                            .map_err(|_| bound_error("sequence bound", raw))?,
                    ))
                } else {
                    Arity::Fixed(inner.parse().map_err(|_| bound_error("array size", raw))?)
                };
                (&type_text[..i], arity)
            }
        };
        let (base, string_capacity) = match base.split_once("<=") {
            Some((b, n)) => (b, n.parse().map_err(|_| bound_error("string bound", raw))?),
            None => (base, 0),
        };
        let ty = if let Some((p, size)) = primitive(base) {
            FieldType::Primitive(p, size)
        } else if base == "string" {
            FieldType::String
        } else if base == "wstring" {
            FieldType::WString
        } else {
            let full = if base.contains('/') {
                base.replace("/msg/", "/")
            } else if base == "Header" {
                "std_msgs/Header".to_string()
            } else {
                format!("{package}/{base}")
            };
            FieldType::Message(full)
        };
        fields.push(Field {
            name: name.to_string(),
            ty,
            arity,
            string_capacity,
        });
    }
    Ok(fields)
}

fn bound_error(what: &'static str, line: &str) -> LayoutError {
    LayoutError::Bound {
        what,
        line: line.to_string(),
    }
}

fn undefined(type_name: &str) -> LayoutError {
    LayoutError::Undefined {
        type_name: type_name.to_string(),
    }
}

impl MessageLayout {
    /// Parses a ros2msg schema (`pkg/msg/Type` and its text with `MSG:` sections).
    pub fn parse(schema_name: &str, text: &str) -> Result<Self, LayoutError> {
        let package = schema_name.split('/').next().unwrap_or("");
        let separator = format!("\n{}\n", "=".repeat(80));
        let mut sections = text.split(separator.as_str());
        let top = parse_fields(sections.next().unwrap_or(""), package)?;
        let mut types = HashMap::new();
        for section in sections {
            let (first, body) = section.split_once('\n').unwrap_or((section, ""));
            let name = first
                .strip_prefix("MSG: ")
                .ok_or_else(|| LayoutError::Section {
                    first: first.to_string(),
                })?
                .trim();
            let name = name.replace("/msg/", "/");
            let pkg = name.split('/').next().unwrap_or("").to_string();
            types.insert(name, parse_fields(body, &pkg)?);
        }
        Ok(Self { top, types })
    }

    /// Whether `path` (dot separated, e.g. `point.z`) names a numeric scalar field.
    pub fn check_numeric(&self, path: &str) -> Result<(), LayoutError> {
        let mut fields = &self.top;
        let parts: Vec<&str> = path.split('.').collect();
        for (i, part) in parts.iter().enumerate() {
            let field =
                fields
                    .iter()
                    .find(|f| f.name == *part)
                    .ok_or_else(|| LayoutError::NoField {
                        field: part.to_string(),
                        fields: fields.iter().map(|f| f.name.clone()).collect(),
                    })?;
            if field.arity != Arity::One {
                return Err(LayoutError::Array {
                    field: part.to_string(),
                });
            }
            match (&field.ty, i + 1 == parts.len()) {
                (FieldType::Primitive(p, _), true) if *p != "bool" => return Ok(()),
                (FieldType::Message(name), false) => {
                    fields = self.types.get(name).ok_or_else(|| undefined(name))?;
                }
                (FieldType::Message(_), true) => {
                    return Err(LayoutError::Message {
                        field: part.to_string(),
                    })
                }
                _ => {
                    return Err(LayoutError::NotANumber {
                        field: part.to_string(),
                    })
                }
            }
        }
        Err(LayoutError::EmptyPath {
            path: path.to_string(),
        })
    }

    /// Whether the message starts with a `std_msgs/Header` named `header`.
    pub fn has_header(&self) -> bool {
        self.top.first().is_some_and(|f| {
            f.name == "header" && f.ty == FieldType::Message("std_msgs/Header".into())
        })
    }

    /// The value of the numeric field at `path` in a CDR message (with its 4-byte header).
    pub fn read_f64(&self, cdr: &[u8], path: &str) -> Result<f64, LayoutError> {
        let little = match cdr.get(1) {
            Some(1) => true,
            Some(0) => false,
            _ => return Err(LayoutError::NoHeader),
        };
        let mut cursor = Cursor {
            data: cdr.get(4..).unwrap_or(&[]),
            pos: 0,
            little,
        };
        let parts: Vec<&str> = path.split('.').collect();
        self.walk(&self.top, &parts, &mut cursor)?
            .ok_or_else(|| LayoutError::NoPath {
                path: path.to_string(),
            })
    }

    fn walk(
        &self,
        fields: &[Field],
        path: &[&str],
        c: &mut Cursor,
    ) -> Result<Option<f64>, LayoutError> {
        for field in fields {
            let wanted = path.first() == Some(&field.name.as_str());
            if wanted && field.arity == Arity::One {
                match &field.ty {
                    FieldType::Primitive(p, size) if path.len() == 1 => {
                        return c.number(p, *size).map(Some)
                    }
                    FieldType::Message(name) => {
                        let inner = self.types.get(name).ok_or_else(|| undefined(name))?;
                        return self.walk(inner, &path[1..], c);
                    }
                    _ => {
                        return Err(LayoutError::NotANumber {
                            field: field.name.clone(),
                        })
                    }
                }
            }
            self.skip(field, c)?;
        }
        Ok(None)
    }

    fn skip_one(&self, ty: &FieldType, c: &mut Cursor) -> Result<(), LayoutError> {
        match ty {
            FieldType::Primitive(_, size) => c.advance(*size, *size),
            FieldType::String => {
                let n = c.u32()? as usize;
                c.advance(n, 1)
            }
            FieldType::WString => {
                let n = c.u32()? as usize;
                c.advance(4 * n, 1)
            }
            FieldType::Message(name) => {
                let inner = self.types.get(name).ok_or_else(|| undefined(name))?;
                for f in inner {
                    self.skip(f, c)?;
                }
                Ok(())
            }
        }
    }

    fn skip(&self, field: &Field, c: &mut Cursor) -> Result<(), LayoutError> {
        let count = match field.arity {
            Arity::One => 1,
            Arity::Fixed(n) => n,
            Arity::Sequence(_) => c.u32()? as usize,
        };
        for _ in 0..count {
            self.skip_one(&field.ty, c)?;
        }
        Ok(())
    }
}

impl MessageLayout {
    /// The ROS 2 type hash (REP 2011, `RIHS01_` + SHA-256 of the type description as rosidl
    /// serialises it), which rosbag2 records as `topic_type_hash`.
    pub fn type_hash(&self, schema_name: &str) -> Result<String, LayoutError> {
        use sha2::Digest;
        let long = |short: &str| match short.split_once('/') {
            Some((pkg, ty)) => format!("{pkg}/msg/{ty}"),
            None => short.to_string(),
        };
        let mut referenced = std::collections::BTreeMap::new();
        let collect = |fields: &[Field], pending: &mut Vec<String>| {
            for f in fields {
                if let FieldType::Message(name) = &f.ty {
                    pending.push(name.clone());
                }
            }
        };
        let mut queue = Vec::new();
        collect(&self.top, &mut queue);
        while let Some(name) = queue.pop() {
            if referenced.contains_key(&name) {
                continue;
            }
            let fields = self.types.get(&name).ok_or_else(|| undefined(&name))?;
            collect(fields, &mut queue);
            referenced.insert(name, fields);
        }
        let describe = |type_name: &str, fields: &[Field]| -> String {
            let fields: Vec<String> = fields
                .iter()
                .map(|f| {
                    let (base_id, nested) = match &f.ty {
                        FieldType::Message(name) => (1, long(name)),
                        FieldType::Primitive(p, _) => (primitive_type_id(p), String::new()),
                        FieldType::String if f.string_capacity > 0 => (21, String::new()),
                        FieldType::String => (17, String::new()),
                        FieldType::WString if f.string_capacity > 0 => (22, String::new()),
                        FieldType::WString => (18, String::new()),
                    };
                    let (id, capacity) = match f.arity {
                        Arity::One => (base_id, 0),
                        Arity::Fixed(n) => (base_id + 48, n),
                        Arity::Sequence(Some(n)) => (base_id + 96, n),
                        Arity::Sequence(None) => (base_id + 144, 0),
                    };
                    format!(
                        "{{\"name\": \"{}\", \"type\": {{\"type_id\": {id}, \"capacity\": {capacity}, \"string_capacity\": {}, \"nested_type_name\": \"{nested}\"}}}}",
                        f.name, f.string_capacity
                    )
                })
                .collect();
            format!(
                "{{\"type_name\": \"{type_name}\", \"fields\": [{}]}}",
                fields.join(", ")
            )
        };
        // Referenced types sorted by their long names, as rosidl does.
        let mut refs: Vec<(String, &Vec<Field>)> =
            referenced.iter().map(|(n, f)| (long(n), *f)).collect();
        refs.sort_by(|a, b| a.0.cmp(&b.0));
        let text = format!(
            "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
            describe(schema_name, &self.top),
            refs.iter()
                .map(|(n, f)| describe(n, f))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let digest = sha2::Sha256::digest(text.as_bytes());
        Ok(format!(
            "RIHS01_{}",
            digest
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect::<String>()
        ))
    }
}

/// type_description_interfaces/msg/FieldType ids of the primitive types.
fn primitive_type_id(kind: &str) -> u8 {
    match kind {
        "int8" => 2,
        "uint8" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "bool" => 15,
        _ => 16, // byte
    }
}

struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
    little: bool,
}

impl Cursor<'_> {
    fn advance(&mut self, len: usize, align: usize) -> Result<(), LayoutError> {
        self.pos = self.pos.div_ceil(align) * align;
        if self.pos + len > self.data.len() {
            return Err(LayoutError::Truncated);
        }
        self.pos += len;
        Ok(())
    }

    fn bytes<const N: usize>(&mut self) -> Result<[u8; N], LayoutError> {
        self.advance(N, N)?;
        let mut out = [0u8; N];
        out.copy_from_slice(&self.data[self.pos - N..self.pos]);
        if !self.little {
            out.reverse();
        }
        Ok(out)
    }

    fn u32(&mut self) -> Result<u32, LayoutError> {
        self.bytes::<4>().map(u32::from_le_bytes)
    }

    fn number(&mut self, kind: &str, size: usize) -> Result<f64, LayoutError> {
        Ok(match (kind, size) {
            ("float64", _) => f64::from_le_bytes(self.bytes::<8>()?),
            ("float32", _) => f32::from_le_bytes(self.bytes::<4>()?) as f64,
            ("int64", _) => i64::from_le_bytes(self.bytes::<8>()?) as f64,
            ("uint64", _) => u64::from_le_bytes(self.bytes::<8>()?) as f64,
            ("int32", _) => i32::from_le_bytes(self.bytes::<4>()?) as f64,
            ("uint32", _) => u32::from_le_bytes(self.bytes::<4>()?) as f64,
            ("int16", _) => i16::from_le_bytes(self.bytes::<2>()?) as f64,
            ("uint16", _) => u16::from_le_bytes(self.bytes::<2>()?) as f64,
            ("int8", _) => i8::from_le_bytes(self.bytes::<1>()?) as f64,
            (_, _) => u8::from_le_bytes(self.bytes::<1>()?) as f64,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, QuarterCarState};
    use crate::record::schema;
    use ros2_client::builtin_interfaces::Time;

    fn cdr<T: serde::Serialize>(value: &T) -> Vec<u8> {
        let mut v = crate::record::CDR_LE_HEADER.to_vec();
        cdr_encoding::to_writer::<_, byteorder::LittleEndian, _>(&mut v, value).unwrap();
        v
    }

    #[test]
    fn reads_fields_behind_strings_and_nested_messages() {
        let layout = MessageLayout::parse(
            schema::QUARTER_CAR_STATE.name,
            &schema::QUARTER_CAR_STATE.data(),
        )
        .unwrap();
        let state = QuarterCarState {
            header: Header::new(Time::from_nanos(1_500_000_000), "a frame id of odd length"),
            step: 42,
            road_displacement: 0.0123,
            sprung_displacement: 1.0,
            unsprung_displacement: 2.0,
            sprung_velocity: 3.0,
            unsprung_velocity: 4.0,
            sprung_acceleration: 5.0,
            unsprung_acceleration: 6.0,
            suspension_travel: 7.0,
            tire_deflection: -8.5,
        };
        let data = cdr(&state);
        assert!(layout.has_header());
        assert_eq!(layout.read_f64(&data, "road_displacement").unwrap(), 0.0123);
        assert_eq!(layout.read_f64(&data, "tire_deflection").unwrap(), -8.5);
        assert_eq!(layout.read_f64(&data, "step").unwrap(), 42.0);
        assert_eq!(layout.read_f64(&data, "header.stamp.sec").unwrap(), 1.0);
        assert_eq!(layout.read_f64(&data, "header.stamp.nanosec").unwrap(), 5e8);
        layout.check_numeric("suspension_travel").unwrap();
        assert!(matches!(
            layout.check_numeric("header"),
            Err(LayoutError::Message { field }) if field == "header"
        ));
        let err = layout.check_numeric("speed").unwrap_err();
        assert!(matches!(&err, LayoutError::NoField { field, .. } if field == "speed"));
        assert!(err.to_string().contains("no field \"speed\""), "{err}");
    }

    #[test]
    fn arrays_and_constants_are_skipped() {
        let text = "uint8 A=1\nfloat64[] xs\nfloat32[3] ys\nstring s\nfloat64 z\n";
        let layout = MessageLayout::parse("pkg/msg/T", text).unwrap();
        #[derive(serde::Serialize)]
        struct T {
            xs: Vec<f64>,
            ys: [f32; 3],
            s: String,
            z: f64,
        }
        let data = cdr(&T {
            xs: vec![1.0, 2.0],
            ys: [1.0, 2.0, 3.0],
            s: "abc".into(),
            z: 9.25,
        });
        assert_eq!(layout.read_f64(&data, "z").unwrap(), 9.25);
        assert!(matches!(
            layout.check_numeric("xs"),
            Err(LayoutError::Array { field }) if field == "xs"
        ));
    }
}
