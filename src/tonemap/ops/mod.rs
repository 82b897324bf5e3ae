//! One file per operator (docs/operators.md: formulas, defaults and references). Each maps
//! (`ImageStats`, `Display`) to a [`super::Prepared`] curve and never touches pixels.

pub mod exponential;
pub mod ferwerda96;
pub mod incident;
pub mod interactive;
pub mod linear_max;
pub mod mean_value;
pub mod min_info_loss;
pub mod schlick94;
pub mod tumblin_rushmeier93;
pub mod tumblin_rushmeier99;
pub mod ward94;
