//! The sRGB transfer curve, both ways: pictures and vertex colours are stored as sRGB, light is
//! computed linear.

/// Linear `[0, 1]` (clamped) to the sRGB curve's value.
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

/// The sRGB curve's value back to linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// An 8-bit sRGB level of a linear value, rounded.
pub fn srgb8(c: f32) -> u8 {
    (linear_to_srgb(c) * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_curve_inverts_and_meets_its_ends() {
        for i in 0..=100 {
            let c = i as f32 / 100.0;
            assert!((srgb_to_linear(linear_to_srgb(c)) - c).abs() < 1e-5, "{c}");
        }
        assert_eq!((srgb8(0.0), srgb8(1.0), srgb8(2.0)), (0, 255, 255));
        // Mid-grey in sRGB, 0.5, is about 0.214 linear.
        assert!((srgb_to_linear(0.5) - 0.214).abs() < 1e-3);
    }
}
