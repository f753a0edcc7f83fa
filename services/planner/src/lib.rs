//! The locomotion planner of the hexapod control stack (Messuri 1985).
//!
//! * [`stability`]: support boundary, static margins, Energy Stability Levels and Margin
//!   (seed section 5.4.2, eq. 5.21), the Optimally Stable Position search (eqs. 5.78-5.82) and
//!   Level Energy Curves (eq. 5.67). Pure functions of foot positions and attitude.

pub mod stability;
