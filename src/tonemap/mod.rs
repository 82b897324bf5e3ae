//! The survey's global tone mapping operators, renderer-independent.
