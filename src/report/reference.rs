//! Published D_xy(kt) curves, embedded in the binary so that a run anywhere can overlay the
//! matching one (files and provenance: `reference-data/README.md`).

/// (name, Ca, Eb, CSV text) of each embedded curve; all are V = 1, η = 0.
const CURVES: &[(&str, f64, f64, &str)] = &[
    (
        "Ramanujan & Pozrikidis 1998",
        0.025,
        0.0,
        include_str!("../../reference-data/rp1998_nh_lambda1_ca0.025.csv"),
    ),
    (
        "Ramanujan & Pozrikidis 1998",
        0.05,
        0.0,
        include_str!("../../reference-data/rp1998_nh_lambda1_ca0.05.csv"),
    ),
    (
        "Ramanujan & Pozrikidis 1998",
        0.1,
        0.0,
        include_str!("../../reference-data/rp1998_nh_lambda1_ca0.1.csv"),
    ),
    (
        "Ramanujan & Pozrikidis 1998",
        0.2,
        0.0,
        include_str!("../../reference-data/rp1998_nh_lambda1_ca0.2.csv"),
    ),
    (
        "Le 2010",
        0.05,
        0.0375,
        include_str!("../../reference-data/bending_ca0.05_eb0.0375_le2010.csv"),
    ),
];

/// Pozrikidis 1995 (J. Fluid Mech. 297), neo-Hookean-type membrane, V = 1: short records (to
/// kt ≈ 0.4–2), a second boundary-integral reference beside R&P 1998. (Ca, CSV text).
const POZRIKIDIS_1995: &[(f64, &str)] = &[
    (
        0.0125,
        include_str!("../../reference-data/pozrikidis1995_nh_lambda1_ca0.0125.csv"),
    ),
    (
        0.025,
        include_str!("../../reference-data/pozrikidis1995_nh_lambda1_ca0.025.csv"),
    ),
    (
        0.05,
        include_str!("../../reference-data/pozrikidis1995_nh_lambda1_ca0.05.csv"),
    ),
    (
        0.1,
        include_str!("../../reference-data/pozrikidis1995_nh_lambda1_ca0.1.csv"),
    ),
    (
        0.2,
        include_str!("../../reference-data/pozrikidis1995_nh_lambda1_ca0.2.csv"),
    ),
];

/// Pozrikidis 1995's D(kt) at capillary number `ca`, if digitised.
pub(crate) fn pozrikidis1995(ca: f64) -> Option<Vec<(f64, f64)>> {
    POZRIKIDIS_1995
        .iter()
        .find(|(c, _)| (c - ca).abs() < 1e-12)
        .map(|(_, text)| parse(text))
}

/// Parses `kt,D` rows, skipping `#` comments and the header.
pub fn parse(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .filter_map(|l| {
            let mut it = l.split(',').map(|v| v.trim().parse::<f64>());
            match (it.next(), it.next()) {
                (Some(Ok(a)), Some(Ok(b))) => Some((a, b)),
                _ => None,
            }
        })
        .collect()
}

/// The published curve for a scene's (Ca, V, η, Eb), if one exists.
pub(crate) fn matching(
    ca: f64,
    v: f64,
    eta: f64,
    eb: f64,
) -> Option<(&'static str, Vec<(f64, f64)>)> {
    if v != 1.0 || eta != 0.0 {
        return None;
    }
    CURVES
        .iter()
        .find(|(_, c, e, _)| (c - ca).abs() < 1e-12 && (e - eb).abs() < 1e-12)
        .map(|(name, _, _, text)| (*name, parse(text)))
}

#[cfg(test)]
mod tests {
    #[test]
    fn curves_parse() {
        let (name, c) = super::matching(0.05, 1.0, 0.0, 0.0).unwrap();
        assert!(name.contains("Pozrikidis") && c.len() > 20);
        assert!(super::matching(0.05, 5.0, 0.0, 0.0).is_none());
        for ca in [0.0125, 0.025, 0.05, 0.1, 0.2] {
            assert!(super::pozrikidis1995(ca).is_some_and(|c| c.len() > 10));
        }
    }
}
