//! `quarter-car info`'s account of simulation control: the pauses, plays, stepping requests
//! and resets of a node recording, in order ([`quarter_car::record::sim_events`]).

use quarter_car::record::sim_events::{SimAction, SimEvent};

/// Most events listed in the text (the JSON has them all).
const LISTED: usize = 50;

/// The text: a summary line, then one line per event.
pub fn print(events: &[SimEvent]) {
    if events.is_empty() {
        return;
    }
    let count = |f: fn(&SimAction) -> bool| events.iter().filter(|e| f(&e.action)).count();
    let steps: u64 = events
        .iter()
        .map(|e| match e.action {
            SimAction::Steps { taken, .. } => taken,
            _ => 0,
        })
        .sum();
    println!(
        "simulation control ({} events: {} pauses, {} plays, {} stepping requests taking {steps} steps, {} resets)",
        events.len(),
        count(|a| matches!(a, SimAction::Pause)),
        count(|a| matches!(a, SimAction::Play)),
        count(|a| matches!(a, SimAction::Steps { .. })),
        count(|a| matches!(a, SimAction::Reset { .. })),
    );
    for e in events.iter().take(LISTED) {
        println!(
            "  at step {:>10}  {:<8}  {}",
            e.step, e.simulation_state, e.action
        );
    }
    if events.len() > LISTED {
        println!(
            "  ... and {} more (--json lists them all)",
            events.len() - LISTED
        );
    }
}
