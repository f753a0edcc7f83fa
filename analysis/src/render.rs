//! `hexapod render`: the operator's top view (hexapod-display's [`TopView`], the seed's Figure
//! 5.3) of one recorded tick, or the whole console as the operator saw it then (`--console`),
//! for documentation and the reference-image tests.

use hexapod_display::{Console, TopView};
use hexapod_ipc_types::{Source, Status};
use hexapod_recording::recording::{RecordedRun, RecordingError, Sample};
use hexapod_vehicle::Vehicle;

/// The console's frames in a second (the display's default `--fps`).
const CONSOLE_FPS: f64 = 20.0;

/// The recorded vehicle.
fn vehicle(run: &RecordedRun) -> Result<Vehicle, RecordingError> {
    Vehicle::from_toml_str(
        &run.attachment_text("vehicle.toml")?,
        "recorded vehicle.toml",
    )
    .map_err(|e| run.content(e.to_string()))
}

/// `hexapod render FILE --tick N --console`: the console at `width` x `height` cells as it
/// stood at tick N, as SVG. It is fed the recording as the display is fed the graph: every plan
/// of the last two seconds (the warnings' hold), drawn at the display's 20 frames a second, and
/// the newest command, feedback, link status and events up to the tick.
pub fn render_console(
    run: &RecordedRun,
    tick: u64,
    width: u16,
    height: u16,
) -> Result<String, RecordingError> {
    if !(20..=400).contains(&width) || !(8..=200).contains(&height) {
        return Err(run.content(format!(
            "a console of {width}x{height} cells: it must be 20-400 wide and 8-200 high"
        )));
    }
    let mut console = Console::new(vehicle(run)?);
    let ticks_per_frame = ((1.0 / run.dt_s()? / CONSOLE_FPS).round() as u64).max(1);
    let from = tick.saturating_sub(2 * CONSOLE_FPS as u64 * ticks_per_frame);
    let plans: Vec<_> = run
        .plans()
        .filter(|p| (from..=tick).contains(&p.stamp.tick))
        .collect();
    let Some(last) = plans.last().copied() else {
        return Err(run.content(format!("no plan for tick {tick}")));
    };
    if last.stamp.tick != tick {
        return Err(run.content(format!("no plan for tick {tick}")));
    }
    for e in run.events().filter(|e| e.stamp.tick <= tick) {
        console.event(e);
    }
    if let Some(s) = run
        .topic(|s| match s {
            Sample::Status(s) if s.service == Source::Link as u32 => Some(*s),
            _ => None,
        })
        .filter(|s: &Status| s.stamp.tick <= tick)
        .last()
    {
        console.status(s);
    }
    let mut commands = run.commands().filter(|c| c.stamp.tick <= tick).peekable();
    let mut feedback = run.feedback().filter(|f| f.stamp.tick <= tick).peekable();
    for p in &plans {
        while let Some(c) = commands.next_if(|c| c.stamp.tick <= p.stamp.tick) {
            console.command(c);
        }
        while let Some(f) = feedback.next_if(|f| f.stamp.tick <= p.stamp.tick) {
            console.feedback(f);
        }
        console.plan(*p);
        if p.stamp.tick % ticks_per_frame == 0 && p.stamp.tick != tick {
            let _ = hexapod_display::console_svg::frame(&mut console, width, height);
        }
    }
    Ok(hexapod_display::console_svg::frame_svg(
        &mut console,
        width,
        height,
    ))
}

/// `hexapod render FILE --tick N -o OUT`: the view of one recorded tick, as SVG or PNG.
pub fn render(
    run: &hexapod_recording::recording::RecordedRun,
    tick: u64,
    title: &str,
) -> Result<String, hexapod_recording::recording::RecordingError> {
    let vehicle = vehicle(run)?;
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
