//! Verdicts on the paper's claims: taken on the exact values, each saying whether the measured
//! values are fine enough to bear it out, written to the report and kept as data.

use serde::Serialize;

pub(super) fn verdict(holds: bool) -> &'static str {
    if holds {
        "**holds**"
    } else {
        "**does not hold**"
    }
}

pub(super) fn not_applicable(reason: &str) -> String {
    format!("**not applicable**: {reason}")
}

pub(super) fn join(v: &[f64], decimals: usize, sep: &str) -> String {
    v.iter()
        .map(|x| format!("{x:.decimals$}"))
        .collect::<Vec<_>>()
        .join(sep)
}

pub(super) fn strictly_increasing(v: &[f64]) -> bool {
    v.windows(2).all(|w| w[1] > w[0])
}

/// Whether the recordings resolve what a verdict rests on, and in words.
pub(super) struct Res {
    pub(super) resolved: bool,
    pub(super) text: String,
}

impl std::fmt::Display for Res {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// The verdict on `holds` (taken on the exact values), or "cannot judge" when the recordings are
/// too coarse to bear it out.
pub(super) fn judge(holds: bool, res: &Res) -> Verdict {
    if res.resolved {
        Verdict::Holds(holds)
    } else {
        Verdict::CannotJudge(format!(
            "{}; on the closed form it {}",
            res.text,
            if holds { "holds" } else { "does not hold" }
        ))
    }
}

/// Whether the measured values bear out an ordering judged on the exact ones: the largest
/// measurement error against the smallest difference the ordering rests on.
pub(super) fn resolution(exact: &[f64], measured: &[Option<f64>]) -> Res {
    let Some(m): Option<Vec<f64>> = measured.iter().copied().collect() else {
        return Res {
            resolved: true,
            text: "some values do not exist on the closed form (no local maximum), so were not measured: judged on the exact values".into(),
        };
    };
    let worst = exact
        .iter()
        .zip(&m)
        .map(|(x, y)| (y - x).abs())
        .fold(0.0, f64::max);
    let gap = exact
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(f64::INFINITY, f64::min);
    let same = exact
        .windows(2)
        .zip(m.windows(2))
        .all(|(x, y)| (x[1] > x[0]) == (y[1] > y[0]));
    if gap > 2.0 * worst && same {
        Res {
            resolved: true,
            text: format!(
                "the measured values, within {worst:.1e} of the exact ones, show the same order"
            ),
        }
    } else {
        Res {
            resolved: false,
            text: format!("the recordings, within {worst:.1e} of the exact values, are too coarse to tell differences of {gap:.1e} apart"),
        }
    }
}

/// A verdict on one of the paper's claims.
pub(super) enum Verdict {
    Holds(bool),
    NotApplicable(String),
    /// The recordings cannot bear a verdict out: why, and what the closed form says.
    CannotJudge(String),
}

/// The report's text and the same verdicts as data.
pub(super) struct Claims {
    pub(super) md: String,
    pub(super) list: Vec<VerdictReport>,
}

/// One verdict as `study.json` gives it.
#[derive(Debug, Clone, Serialize)]
pub(super) struct VerdictReport {
    section: String,
    claim: String,
    /// `holds`, `does not hold`, `not applicable` or `cannot judge`.
    verdict: &'static str,
    detail: String,
}

impl Claims {
    pub(super) fn claim(&mut self, section: &str, claim: &str, v: Verdict, detail: &str) {
        let (word, text) = match &v {
            Verdict::Holds(h) => (
                if *h { "holds" } else { "does not hold" },
                verdict(*h).to_string(),
            ),
            Verdict::NotApplicable(why) => ("not applicable", not_applicable(why)),
            Verdict::CannotJudge(why) => ("cannot judge", format!("**cannot judge**: {why}")),
        };
        self.md
            .push_str(&format!("- {claim}: {text} ({detail}).\n"));
        self.list.push(VerdictReport {
            section: section.into(),
            claim: claim.into(),
            verdict: word,
            detail: detail.into(),
        });
    }
}

/// Which of `exact` `pick` chooses, and whether the measured values choose the same and resolve
/// the margin it wins by.
pub(super) fn resolution_pick(
    exact: &[f64],
    measured: &[Option<f64>],
    pick: &dyn Fn(&[f64]) -> usize,
) -> Res {
    let Some(m): Option<Vec<f64>> = measured.iter().copied().collect() else {
        return Res {
            resolved: true,
            text: "some values do not exist on the closed form, so were not measured: judged on the exact values".into(),
        };
    };
    let best = pick(exact);
    let worst = exact
        .iter()
        .zip(&m)
        .map(|(x, y)| (y - x).abs())
        .fold(0.0, f64::max);
    let margin = exact
        .iter()
        .enumerate()
        .filter(|(j, _)| *j != best)
        .map(|(_, x)| (x - exact[best]).abs())
        .fold(f64::INFINITY, f64::min);
    if pick(&m) == best && margin > 2.0 * worst {
        Res {
            resolved: true,
            text: format!(
                "the measured values, within {worst:.1e} of the exact ones, pick the same"
            ),
        }
    } else {
        Res {
            resolved: false,
            text: format!("the recordings, within {worst:.1e} of the exact values, cannot resolve a margin of {margin:.1e}"),
        }
    }
}

pub(super) fn argmax(v: &[f64]) -> usize {
    v.iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|x| x.0)
        .unwrap_or(0)
}

pub(super) fn argmin(v: &[f64]) -> usize {
    v.iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|x| x.0)
        .unwrap_or(0)
}
