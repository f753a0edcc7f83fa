//! `hexapod replay FILE --console`: a recording played into the operator console, in this
//! terminal, as a video is: play and pause, step a tick either way, seek to a tick or a time of
//! the run, faster and slower, and jump from event to event. Nothing is recomputed: the console
//! is fed the recorded plans, feedback, commands, status and events up to the tick shown.
//!
//! The player's state ([`Player`]) is plain logic, tested without a terminal; [`run`] is the
//! terminal's loop around it. A seek feeds a fresh console the samples of the ticks before the
//! one asked for (the console holds its warnings and events a while), so any tick looks as it
//! did when the run reached it.

use std::time::{Duration, Instant};

use hexapod_display::{Console, RunClock};
use hexapod_recording::recording::{RecordedRun, Sample};
use hexapod_vehicle::Vehicle;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind};
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Style};
use ratatui::widgets::Paragraph;

use crate::playback::At;

/// Frames a second.
const FPS: f64 = 20.0;
/// Ticks fed to a fresh console before the tick a seek lands on (what it holds on screen).
const LEAD_TICKS: u64 = 300;
/// The slowest and fastest playing.
const SPEEDS: (f64, f64) = (0.125, 64.0);

/// A recording's samples by tick, and where the player is in them.
pub struct Player {
    vehicle: Vehicle,
    dt_s: f64,
    /// Every sample the console shows, with its tick, in tick order (file order within a tick).
    samples: Vec<(u64, Sample)>,
    /// The events' ticks and texts, in order.
    events: Vec<(u64, String)>,
    first_tick: u64,
    last_tick: u64,
    /// The tick shown (fractional while playing).
    at: f64,
    /// Samples fed so far (an index into `samples`).
    fed: usize,
    /// Playing or paused.
    pub playing: bool,
    /// Times the recorded pace.
    pub speed: f64,
    console: Console,
    /// A seek being typed (`g`, then a tick or a time, then Enter).
    pub typing: Option<String>,
    /// The player's answer to the last key (a seek that went nowhere).
    pub said: Option<String>,
}

/// What a key does to the player.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// Space: play or pause.
    Toggle,
    /// One tick on (and pause).
    Next,
    /// One tick back (and pause).
    Back,
    /// Twice as fast.
    Faster,
    /// Half as fast.
    Slower,
    /// The next event.
    NextEvent,
    /// The previous event.
    PreviousEvent,
    /// Start typing a seek.
    Seek,
    /// A character of a seek being typed.
    Char(char),
    /// A seek typed: go there.
    Enter,
    /// Undo the last character of a seek.
    Backspace,
    /// Stop typing, or end the replay.
    Quit,
}

impl Player {
    /// A player of `run` at its first tick, paused.
    pub fn new(run: &RecordedRun) -> anyhow::Result<Player> {
        let vehicle = Vehicle::from_toml_str(
            &run.header.attachment_text("vehicle.toml")?,
            "recorded vehicle.toml",
        )?;
        let dt_s = run.dt_s()?;
        let mut samples: Vec<(u64, Sample)> = run
            .samples
            .iter()
            .filter(|(_, s)| {
                matches!(
                    s,
                    Sample::Plan(_)
                        | Sample::Feedback(_)
                        | Sample::Command(_)
                        | Sample::Status(_)
                        | Sample::Event(_)
                )
            })
            .map(|(_, s)| (s.topic_and_stamp().1.tick, *s))
            .collect();
        samples.sort_by_key(|(t, _)| *t);
        let events = samples
            .iter()
            .filter_map(|(t, s)| match s {
                Sample::Event(e) => Some((*t, e.text())),
                _ => None,
            })
            .collect();
        let (first_tick, last_tick) = match (samples.first(), samples.last()) {
            (Some(a), Some(b)) => (a.0, b.0),
            _ => anyhow::bail!(
                "{}: nothing to show (no plan, feedback or event)",
                run.header.path
            ),
        };
        let console = Console::new(vehicle.clone()).with_clock(RunClock {
            dt_s,
            script_end_tick: None,
        });
        let mut p = Player {
            vehicle,
            dt_s,
            samples,
            events,
            first_tick,
            last_tick,
            at: first_tick as f64,
            fed: 0,
            playing: false,
            speed: 1.0,
            console,
            typing: None,
            said: None,
        };
        p.feed_to(first_tick);
        Ok(p)
    }

    /// The tick shown.
    pub fn tick(&self) -> u64 {
        self.at as u64
    }

    /// The recording's first and last ticks.
    pub fn span(&self) -> (u64, u64) {
        (self.first_tick, self.last_tick)
    }

    /// The console, as it shows the tick.
    pub fn console(&mut self) -> &mut Console {
        &mut self.console
    }

    /// Feeds the console every sample up to `tick`.
    fn feed_to(&mut self, tick: u64) {
        while let Some((t, s)) = self.samples.get(self.fed)
            && *t <= tick
        {
            match *s {
                Sample::Plan(m) => self.console.plan(m),
                Sample::Feedback(m) => self.console.feedback(m),
                Sample::Command(m) => self.console.command(m),
                Sample::Status(m) => self.console.status(m),
                Sample::Event(m) => self.console.event(m),
                _ => {}
            }
            self.fed += 1;
        }
    }

    /// Goes to `tick` (within the recording): a fresh console fed the ticks before it.
    pub fn seek(&mut self, tick: u64) {
        let tick = tick.clamp(self.first_tick, self.last_tick);
        self.console = Console::new(self.vehicle.clone()).with_clock(RunClock {
            dt_s: self.dt_s,
            script_end_tick: None,
        });
        let from = tick.saturating_sub(LEAD_TICKS);
        self.fed = self.samples.partition_point(|(t, _)| *t < from);
        self.at = tick as f64;
        self.feed_to(tick);
    }

    /// Plays on by `wall_s` of the wall clock (at the speed), if playing; stops at the end.
    pub fn advance(&mut self, wall_s: f64) {
        if !self.playing {
            return;
        }
        self.at = (self.at + wall_s * self.speed / self.dt_s).min(self.last_tick as f64);
        self.feed_to(self.tick());
        if self.tick() >= self.last_tick {
            self.playing = false;
        }
    }

    /// A key; false when the replay ends.
    pub fn key(&mut self, key: Key) -> bool {
        self.said = None;
        if let Some(text) = &mut self.typing {
            match key {
                Key::Char(c) => text.push(c),
                Key::Backspace => {
                    text.pop();
                }
                Key::Enter => {
                    let typed = text.clone();
                    self.typing = None;
                    match typed.trim().parse::<At>() {
                        Ok(at) => self.seek(at.tick(self.dt_s)),
                        Err(why) => self.said = Some(why.to_string()),
                    }
                }
                Key::Quit => self.typing = None,
                _ => {}
            }
            return true;
        }
        match key {
            Key::Toggle => {
                if self.tick() >= self.last_tick {
                    self.seek(self.first_tick);
                }
                self.playing = !self.playing;
            }
            Key::Next => {
                self.playing = false;
                let next = (self.tick() + 1).min(self.last_tick);
                self.at = next as f64;
                self.feed_to(next);
            }
            Key::Back => {
                self.playing = false;
                self.seek(self.tick().saturating_sub(1));
            }
            Key::Faster => self.speed = (self.speed * 2.0).min(SPEEDS.1),
            Key::Slower => self.speed = (self.speed / 2.0).max(SPEEDS.0),
            Key::NextEvent => match self.events.iter().find(|(t, _)| *t > self.tick()) {
                Some(&(t, _)) => self.seek(t),
                None => self.said = Some("no event after this tick".to_owned()),
            },
            Key::PreviousEvent => match self.events.iter().rev().find(|(t, _)| *t < self.tick()) {
                Some(&(t, _)) => self.seek(t),
                None => self.said = Some("no event before this tick".to_owned()),
            },
            Key::Seek => {
                self.playing = false;
                self.typing = Some(String::new());
            }
            Key::Quit => return false,
            Key::Char(_) | Key::Enter | Key::Backspace => {}
        }
        true
    }

    /// The player's line: where, how fast, the event here, and the keys.
    pub fn status_line(&self) -> String {
        if let Some(text) = &self.typing {
            return format!("seek to (a tick, or a time: 30s), Enter: {text}_");
        }
        let tick = self.tick();
        let event = self
            .events
            .iter()
            .rev()
            .find(|(t, _)| *t <= tick)
            .map(|(t, e)| format!("  last event tick {t}: {e}"))
            .unwrap_or_default();
        let said = self
            .said
            .as_ref()
            .map(|s| format!("  ({s})"))
            .unwrap_or_default();
        format!(
            "{} tick {tick}/{} t {:.1} s {}x{said}  space play  ,. step  -+ speed  np events  g seek  q quit{event}",
            if self.playing { "PLAYING" } else { "PAUSED" },
            self.last_tick,
            tick as f64 * self.dt_s,
            self.speed,
        )
    }
}

fn key_of(code: KeyCode) -> Option<Key> {
    Some(match code {
        KeyCode::Char(' ') => Key::Toggle,
        KeyCode::Char('.') | KeyCode::Right => Key::Next,
        KeyCode::Char(',') | KeyCode::Left => Key::Back,
        KeyCode::Char('+' | '=') => Key::Faster,
        KeyCode::Char('-') => Key::Slower,
        KeyCode::Char('n') => Key::NextEvent,
        KeyCode::Char('p') => Key::PreviousEvent,
        KeyCode::Char('g') => Key::Seek,
        KeyCode::Char('q') | KeyCode::Esc => Key::Quit,
        KeyCode::Enter => Key::Enter,
        KeyCode::Backspace => Key::Backspace,
        KeyCode::Char(c) => Key::Char(c),
        _ => return None,
    })
}

/// Plays `run` in this terminal until q.
pub fn run(run: &RecordedRun) -> anyhow::Result<()> {
    let mut player = Player::new(run)?;
    player.playing = true;
    let mut terminal = ratatui::try_init()
        .map_err(|e| anyhow::anyhow!("the console needs a terminal (stdin and stdout): {e}"))?;
    let period = Duration::from_secs_f64(1.0 / FPS);
    let mut last = Instant::now();
    let result = (|| -> anyhow::Result<()> {
        loop {
            let now = Instant::now();
            player.advance(now.duration_since(last).as_secs_f64());
            last = now;
            terminal.draw(|f| {
                let [main, status] =
                    Layout::vertical([Constraint::Min(3), Constraint::Length(1)]).areas(f.area());
                player.console().draw_in(f, main);
                f.render_widget(
                    Paragraph::new(player.status_line()).style(Style::new().fg(Color::Cyan)),
                    status,
                );
            })?;
            let until = now + period;
            while let Some(left) = until.checked_duration_since(Instant::now()) {
                if !event::poll(left)? {
                    break;
                }
                if let Event::Key(k) = event::read()?
                    && k.kind != KeyEventKind::Release
                    && let Some(key) = key_of(k.code)
                    && !player.key(key)
                {
                    return Ok(());
                }
            }
        }
    })();
    ratatui::restore();
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn golden() -> RecordedRun {
        RecordedRun::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../recordings/golden/walk-short.mcap"),
        )
        .unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn the_player_plays_pauses_steps_seeks_and_jumps_to_events() {
        let mut p = Player::new(&golden()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(p.span(), (0, 2999));
        assert!(p.status_line().starts_with("PAUSED tick 0/2999 t 0.0 s 1x"));
        p.key(Key::Toggle);
        p.advance(0.5);
        assert_eq!(p.tick(), 50, "half a second at 1x");
        p.key(Key::Faster);
        p.advance(0.5);
        assert_eq!(p.tick(), 150, "then at 2x");
        p.key(Key::Toggle);
        p.advance(1.0);
        assert_eq!(p.tick(), 150, "paused");
        p.key(Key::Next);
        assert_eq!(p.tick(), 151);
        p.key(Key::Back);
        p.key(Key::Back);
        assert_eq!(p.tick(), 149);
        for k in [
            Key::Seek,
            Key::Char('2'),
            Key::Char('2'),
            Key::Char('s'),
            Key::Enter,
        ] {
            p.key(k);
        }
        assert_eq!(p.tick(), 2200, "22 s of the run");
        for k in [Key::Seek, Key::Char('x'), Key::Enter] {
            p.key(k);
        }
        assert!(
            p.status_line().contains("neither a tick"),
            "{}",
            p.status_line()
        );
        assert_eq!(p.tick(), 2200, "a bad seek goes nowhere");
        p.seek(1);
        p.key(Key::NextEvent);
        assert!(p.tick() > 1, "the next event's tick");
        assert!(
            p.status_line()
                .contains(&format!("last event tick {}", p.tick())),
            "{}",
            p.status_line()
        );
        p.key(Key::PreviousEvent);
        assert!(
            p.status_line().contains("last event tick 0"),
            "{}",
            p.status_line()
        );
        p.seek(99_999);
        assert_eq!(p.tick(), 2999, "a seek stays in the recording");
        p.key(Key::Toggle);
        assert_eq!(p.tick(), 0, "play at the end starts again");
        assert!(!p.key(Key::Quit));
    }
}
