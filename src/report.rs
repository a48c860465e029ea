//! Helpers for the report structs that become JSON documents (`--json`, `study.json`) and CSV
//! rows: each report is a `#[derive(Serialize)]` struct, and these cover what a plain field
//! cannot say.

use serde::{Serialize, Serializer};

/// One key named at run time (a gain's unit suffix: `gain_m_per_m`, `gain_per_s2`), flattened
/// into the struct around it with `#[serde(flatten)]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Keyed<T>(pub String, pub T);

impl<T: Serialize> Serialize for Keyed<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(Some(1))?;
        map.serialize_entry(&self.0, &self.1)?;
        map.end()
    }
}

/// A number as Rust prints it (`100`, `0.25`, `NaN`), for CSV fields with
/// `#[serde(serialize_with = "as_display")]`: the csv crate itself would print `100.0`.
pub fn as_display<S: Serializer>(v: &f64, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.collect_str(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_keyed_field_takes_its_name_among_the_others() {
        #[derive(Serialize)]
        struct Estimate {
            frequency_hz: f64,
            #[serde(flatten)]
            gain: Keyed<f64>,
        }
        let e = Estimate {
            frequency_hz: 2.0,
            gain: Keyed("gain_per_s2".into(), 1.5),
        };
        assert_eq!(
            serde_json::to_string(&e).unwrap(),
            r#"{"frequency_hz":2.0,"gain_per_s2":1.5}"#
        );
    }

    #[test]
    fn a_displayed_csv_number_has_rusts_digits() {
        #[derive(Serialize)]
        struct Row {
            #[serde(serialize_with = "as_display")]
            f: f64,
        }
        let mut csv = csv::Writer::from_writer(Vec::new());
        for f in [100.0, 0.1 + 0.2, 1e-7, f64::NAN] {
            csv.serialize(Row { f }).unwrap();
        }
        let text = String::from_utf8(csv.into_inner().unwrap()).unwrap();
        assert_eq!(text, "f\n100\n0.30000000000000004\n0.0000001\nNaN\n");
    }
}
