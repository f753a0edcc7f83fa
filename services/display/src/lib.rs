//! The operator's display (seed section 5.3.2, Figure 5.3; docs/architecture.md): the top view
//! with every item of the seed's figure, the pitch and roll views, and the numbers and warnings
//! the operator needs, drawn from what the Plan carries.
//!
//! * [`top_view`]: the view of one tick as geometry.
//! * [`svg`]: the view as SVG (the headless frames of `hexapod render`).
//! * [`console`]: the terminal console (ratatui), fed the newest samples.
//! * [`console_svg`]: a console frame as SVG (`hexapod render --console`).
//! * [`keys`]: which terminal keys the console publishes on the `key` topic.
//! * [`mode_help`]: what the stick and the keys do in each mode, for the console.

pub mod console;
pub mod console_svg;
pub mod keys;
pub mod mode_help;
pub mod svg;
pub mod task;
pub mod top_view;

pub use console::{Console, RunClock};
pub use top_view::TopView;
