//! rcl's typing of a YAML scalar (`rcl_yaml_param_parser`'s `get_value`): a quoted or `!!str`
//! scalar is a string, then the boolean words, then what C's `strtol` reads whole is an
//! integer, then what `strtod` reads whole is a double, else a string. Pure; used by
//! [`super::params_file`] for parameter files and `-p name:=value`.

use ros2_client::ParameterValue;
use saphyr_parser::{ScalarStyle, Tag};

const TRUE_WORDS: [&str; 11] = [
    "Y", "y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON",
];
const FALSE_WORDS: [&str; 11] = [
    "N", "n", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF",
];

/// rcl's `get_value`: the type of a scalar from its text and style.
pub(super) fn typed_scalar(text: &str, style: ScalarStyle, tag: Option<&Tag>) -> ParameterValue {
    let quoted = matches!(style, ScalarStyle::SingleQuoted | ScalarStyle::DoubleQuoted);
    let str_tag = tag.is_some_and(|t| t.is_yaml_core_schema() && t.suffix == "str");
    if quoted || str_tag {
        return ParameterValue::String(text.to_owned());
    }
    if TRUE_WORDS.contains(&text) {
        return ParameterValue::Boolean(true);
    }
    if FALSE_WORDS.contains(&text) {
        return ParameterValue::Boolean(false);
    }
    if let Some(i) = c_strtol(text) {
        return ParameterValue::Integer(i);
    }
    if let Some(d) = c_strtod(text) {
        return ParameterValue::Double(d);
    }
    ParameterValue::String(text.to_owned())
}

/// C's `strtol(text, &end, 0)` on 64-bit Linux, accepted only when it reads the whole text
/// without overflow: optional sign, then `0x`/`0X` hexadecimal, `0` octal, or decimal.
pub(super) fn c_strtol(text: &str) -> Option<i64> {
    let s = text.trim_start_matches([' ', '\t', '\n', '\r', '\x0b', '\x0c']);
    let (negative, digits) = match s.as_bytes().first()? {
        b'-' => (true, &s[1..]),
        b'+' => (false, &s[1..]),
        _ => (false, s),
    };
    let (radix, body) = if (digits.starts_with("0x") || digits.starts_with("0X"))
        && digits[2..]
            .bytes()
            .next()
            .is_some_and(|c| c.is_ascii_hexdigit())
    {
        (16, &digits[2..])
    } else if digits.starts_with('0') && digits.len() > 1 {
        (8, &digits[1..])
    } else {
        (10, digits)
    };
    if body.is_empty() || !body.bytes().all(|c| (c as char).is_digit(radix)) {
        return None;
    }
    let magnitude = u64::from_str_radix(body, radix).ok()?;
    if negative {
        if magnitude <= i64::MAX as u64 + 1 {
            Some((magnitude as i64).wrapping_neg())
        } else {
            None
        }
    } else {
        i64::try_from(magnitude).ok()
    }
}

/// rcl's double check: YAML's `.inf`/`.nan` spellings, else C's `strtod` reading the whole
/// text without range error (decimal and exponent forms, `inf`, `infinity`, `nan`).
pub(super) fn c_strtod(text: &str) -> Option<f64> {
    const SPECIAL: [(&str, f64); 12] = [
        (".nan", f64::NAN),
        (".NaN", f64::NAN),
        (".NAN", f64::NAN),
        (".inf", f64::INFINITY),
        (".Inf", f64::INFINITY),
        (".INF", f64::INFINITY),
        ("+.inf", f64::INFINITY),
        ("+.Inf", f64::INFINITY),
        ("+.INF", f64::INFINITY),
        ("-.inf", f64::NEG_INFINITY),
        ("-.Inf", f64::NEG_INFINITY),
        ("-.INF", f64::NEG_INFINITY),
    ];
    if let Some((_, v)) = SPECIAL.iter().find(|(s, _)| *s == text) {
        return Some(*v);
    }
    let s = text.trim_start_matches([' ', '\t', '\n', '\r', '\x0b', '\x0c']);
    // Rust's parser takes a few spellings strtod does not ("infinity" it shares; "1_0" neither).
    let value: f64 = s.parse().ok()?;
    let lower = s.to_ascii_lowercase();
    let named = lower.contains("inf") || lower.contains("nan");
    if value.is_infinite() && !named {
        return None; // overflow: ERANGE
    }
    if value == 0.0 {
        let mantissa = lower.split('e').next().unwrap_or("");
        if mantissa.bytes().any(|c| (b'1'..=b'9').contains(&c)) {
            return None; // underflow: ERANGE
        }
    }
    Some(value)
}
