//! The Pareto front between comfort and road holding, and a design judged against it.

use super::{optimize, Design, Limits, Objective, OptimizeError, SearchRange};
use crate::model::Params;

/// The Pareto front of comfort (Wk-weighted RMS acceleration) against road holding (RMS
/// dynamic tyre load ratio), both minimised, over the designs that meet the working-space
/// limit: comfort ascending, road-holding ratio descending.
pub fn pareto_front(designs: &[Design], max_rms_working_space_m: Option<f64>) -> Vec<Design> {
    let mut candidates: Vec<Design> = designs
        .iter()
        .filter(|d| max_rms_working_space_m.is_none_or(|l| d.metrics.rms_working_space_m <= l))
        .copied()
        .collect();
    candidates.sort_by(|a, b| {
        a.comfort_m_per_s2()
            .total_cmp(&b.comfort_m_per_s2())
            .then(a.road_holding_ratio().total_cmp(&b.road_holding_ratio()))
    });
    let mut front: Vec<Design> = Vec::new();
    for d in candidates {
        if front
            .last()
            .is_none_or(|last| d.road_holding_ratio() < last.road_holding_ratio())
        {
            front.push(d);
        }
    }
    front
}

/// The Pareto front traced exactly by the epsilon-constraint method: for `points` levels of the
/// road-holding ratio, those of `grid_front` designs (from [`pareto_front`]) spread evenly along
/// it, the comfort optimum under that tyre-load limit and the working-space
/// limit, each by [`optimize`] over `range` (its own grid of `range.points_per_axis`), with the
/// grid front's two ends. The result holds only non-dominated designs, comfort ascending.
pub fn refine_front(
    objective: &Objective,
    base: &Params,
    range: &SearchRange,
    max_rms_working_space_m: Option<f64>,
    grid_front: &[Design],
    points: usize,
) -> Result<Vec<Design>, OptimizeError> {
    let (Some(first), Some(last)) = (grid_front.first(), grid_front.last()) else {
        return Ok(Vec::new());
    };
    let mut designs: Vec<Design> = vec![*first, *last];
    // The levels: the road holding of grid-front designs spread evenly along it by index (the
    // grid front is dense where the front bends, unlike even steps in either objective).
    for level in thin_front(grid_front, points.max(2))
        .iter()
        .map(|d| d.road_holding_ratio())
    {
        let limits = Limits {
            max_rms_working_space_m,
            max_rms_dynamic_tire_load_ratio: Some(level * (1.0 + 1e-9)),
        };
        if let Ok(opt) = optimize(objective, base, range, &limits) {
            designs.push(opt.best);
        }
    }
    let front = pareto_front(&designs, max_rms_working_space_m);
    Ok(front)
}

/// At most `n` points of a front, evenly spread along it by index, ends kept.
pub fn thin_front(front: &[Design], n: usize) -> Vec<Design> {
    if front.len() <= n || n < 2 {
        return front.to_vec();
    }
    (0..n)
        .map(|i| front[(i * (front.len() - 1) + (n - 1) / 2) / (n - 1)])
        .collect()
}

/// How a design compares with the Pareto front.
#[derive(Debug, Clone, PartialEq)]
pub struct Judgement {
    /// The design judged.
    pub design: Design,
    /// Whether it meets the limits.
    pub meets_limits: bool,
    /// Whether some front design is better in both comfort and road holding.
    pub dominated: bool,
    /// The front's comfort at the design's road holding [m/s^2] (interpolated), if the front
    /// reaches that road holding.
    pub front_comfort_at_same_road_holding_m_per_s2: Option<f64>,
    /// The front's road holding at the design's comfort (interpolated), if the front reaches
    /// that comfort.
    pub front_road_holding_at_same_comfort: Option<f64>,
    /// A sentence for reports.
    pub verdict: String,
}

/// Linear interpolation of `y` at `x` along points sorted by ascending `x`.
fn interpolate(points: &[(f64, f64)], x: f64) -> Option<f64> {
    if points.is_empty() || x < points[0].0 || x > points[points.len() - 1].0 {
        return None;
    }
    for w in points.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        if x >= x0 && x <= x1 {
            return Some(if x1 > x0 {
                y0 + (y1 - y0) * (x - x0) / (x1 - x0)
            } else {
                y0.min(y1)
            });
        }
    }
    Some(points[0].1)
}

/// Judges `design` against `front` (from [`pareto_front`] or [`refine_front`]) and the
/// `limits`. A design within 1 % of the front (interpolated linearly between its designs) in
/// both directions counts as on it.
pub fn judge(front: &[Design], design: &Design, limits: &Limits) -> Judgement {
    let comfort = design.comfort_m_per_s2();
    let holding = design.road_holding_ratio();
    // Front as comfort(holding): holding ascending.
    let mut by_holding: Vec<(f64, f64)> = front
        .iter()
        .map(|f| (f.road_holding_ratio(), f.comfort_m_per_s2()))
        .collect();
    by_holding.sort_by(|a, b| a.0.total_cmp(&b.0));
    let by_comfort: Vec<(f64, f64)> = front
        .iter()
        .map(|f| (f.comfort_m_per_s2(), f.road_holding_ratio()))
        .collect();
    let front_comfort = interpolate(&by_holding, holding);
    let front_holding = interpolate(&by_comfort, comfort);
    // Dominated: a front design better in both by over 1 %, or the front (interpolated between
    // its designs) over 1 % better in one at the same value of the other.
    let dominated = front
        .iter()
        .any(|f| f.comfort_m_per_s2() < comfort * 0.99 && f.road_holding_ratio() < holding * 0.99)
        || front_comfort.is_some_and(|c| c < comfort * 0.99)
        || front_holding.is_some_and(|h| h < holding * 0.99);
    let meets_limits = limits.met_by(&design.metrics);
    let mut verdict = if dominated {
        let mut parts = Vec::new();
        if let Some(c) = front_comfort {
            parts.push(format!(
                "{:.1} % less weighted acceleration at the same road holding",
                (1.0 - c / comfort) * 100.0
            ));
        }
        if let Some(h) = front_holding {
            parts.push(format!(
                "{:.1} % less dynamic tyre load at the same comfort",
                (1.0 - h / holding) * 100.0
            ));
        }
        format!(
            "dominated: the front offers {}",
            if parts.is_empty() {
                "better comfort and road holding".to_string()
            } else {
                parts.join(", or ")
            }
        )
    } else {
        "on the Pareto front (within 1 %)".to_string()
    };
    if !meets_limits {
        let (ws, tl) = limits.misses(&design.metrics);
        let mut misses = Vec::new();
        if ws > 0.0 {
            misses.push(format!("working space by {:.1} %", ws * 100.0));
        }
        if tl > 0.0 {
            misses.push(format!("dynamic tyre load by {:.1} %", tl * 100.0));
        }
        verdict.push_str(&format!("; it misses the limits: {}", misses.join(", ")));
    }
    Judgement {
        design: *design,
        meets_limits,
        dominated,
        front_comfort_at_same_road_holding_m_per_s2: front_comfort,
        front_road_holding_at_same_comfort: front_holding,
        verdict,
    }
}
