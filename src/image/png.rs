//! 8-bit sRGB PNG output of display values, written atomically.
