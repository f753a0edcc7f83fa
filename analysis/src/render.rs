//! `hexapod render`: the operator's top view (hexapod-display's [`TopView`], the seed's Figure
//! 5.3) of one recorded tick, for documentation and the reference-image tests.

use hexapod_display::TopView;
use hexapod_vehicle::Vehicle;

/// `hexapod render FILE --tick N -o OUT`: the view of one recorded tick, as SVG or PNG.
pub fn render(
    run: &hexapod_recording::recording::RecordedRun,
    tick: u64,
    title: &str,
) -> Result<String, hexapod_recording::recording::RecordingError> {
    let vehicle = Vehicle::from_toml_str(
        &run.attachment_text("vehicle.toml")?,
        "recorded vehicle.toml",
    )
    .map_err(|e| run.content(e.to_string()))?;
    let plan = run
        .plans()
        .find(|p| p.stamp.tick == tick)
        .ok_or_else(|| run.content(format!("no plan for tick {tick}")))?;
    let feedback = run
        .feedback()
        .find(|f| f.stamp.seq == plan.feedback_seq)
        .ok_or_else(|| run.content(format!("tick {tick}: its feedback is not in the recording")))?;
    Ok(TopView::new(&vehicle, &plan, &feedback).svg(title))
}
