//! Every committed figure renders: each SVG under `reports/` is parsed and rasterised with
//! resvg (the renderer many viewers and converters use), and must draw something besides its
//! white background. A figure that a viewer would show broken or empty fails the gate. The
//! rasters go to `target/verification/figures/` (one PNG per SVG) for looking at. Each SVG must
//! also be shown in `reports/README.md`, the figures' index (embedded as `![](path)`), so that
//! no figure is committed without a sentence on what it shows and the command that made it.
//!
//! Text is drawn with the machine's system fonts (the plots ask for `sans-serif`, mapped to the
//! first sans family found, DejaVu Sans on Debian); when the machine has a font, every `<text>`
//! of every figure must come out as glyphs. Without any font (nothing to draw text with) only
//! the axes, markers and curves are held to render.

use std::path::{Path, PathBuf};

fn svgs(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().collect();
    entries.sort_by_key(|e| e.path());
    for e in entries {
        let p = e.path();
        if p.is_dir() {
            svgs(&p, out);
        } else if p.extension().is_some_and(|x| x == "svg") {
            out.push(p);
        }
    }
}

/// Text nodes of the tree that became glyph outlines.
fn glyph_texts(g: &resvg::usvg::Group) -> usize {
    g.children()
        .iter()
        .map(|n| match n {
            resvg::usvg::Node::Group(g) => glyph_texts(g),
            resvg::usvg::Node::Text(t) => usize::from(!t.flattened().children().is_empty()),
            _ => 0,
        })
        .sum()
}

#[test]
fn every_committed_svg_renders() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    svgs(&root.join("reports"), &mut files);
    assert!(
        files.len() >= 10,
        "found only {} SVGs under reports/",
        files.len()
    );
    let mut opt = resvg::usvg::Options::default();
    opt.fontdb_mut().load_system_fonts();
    let fonts = opt.fontdb.len();
    let sans = opt
        .fontdb
        .faces()
        .flat_map(|f| f.families.iter().map(|(n, _)| n.clone()))
        .filter(|n| n.contains("Sans") && !n.contains("Mono"))
        .min();
    if let Some(s) = &sans {
        opt.fontdb_mut().set_sans_serif_family(s.clone());
    }
    let out = crate::common::out_dir("figures");
    let index = std::fs::read_to_string(root.join("reports/README.md")).unwrap();
    let mut bad = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&root).unwrap().display().to_string();
        let in_reports = f.strip_prefix(root.join("reports")).unwrap().display();
        if !index.contains(&format!("]({in_reports})")) {
            bad.push(format!(
                "{rel}: not shown in reports/README.md, the figures' index"
            ));
        }
        let data = std::fs::read(f).unwrap();
        let tree = match resvg::usvg::Tree::from_data(&data, &opt) {
            Ok(t) => t,
            Err(e) => {
                bad.push(format!("{rel}: does not parse: {e}"));
                continue;
            }
        };
        let texts = String::from_utf8_lossy(&data).matches("<text").count();
        let drawn = glyph_texts(tree.root());
        if sans.is_some() && drawn < texts {
            bad.push(format!("{rel}: {drawn} of {texts} texts drawn as glyphs"));
        }
        let size = tree.size().to_int_size();
        let Some(mut pix) = resvg::tiny_skia::Pixmap::new(size.width(), size.height()) else {
            bad.push(format!("{rel}: empty size {size:?}"));
            continue;
        };
        resvg::render(
            &tree,
            resvg::tiny_skia::Transform::default(),
            &mut pix.as_mut(),
        );
        // Pixels that are neither white nor transparent: the figure's ink.
        let ink = pix
            .pixels()
            .iter()
            .filter(|p| p.alpha() > 0 && (p.red() < 230 || p.green() < 230 || p.blue() < 230))
            .count();
        let frac = ink as f64 / (size.width() * size.height()) as f64;
        if frac < 0.005 {
            bad.push(format!(
                "{rel}: renders almost nothing ({:.2} % ink)",
                100.0 * frac
            ));
        }
        let png = out.join(rel.replace('/', "__")).with_extension("png");
        pix.save_png(&png).unwrap();
    }
    eprintln!(
        "{} SVGs rendered ({fonts} system font faces, sans-serif = {sans:?})",
        files.len()
    );
    assert!(
        bad.is_empty(),
        "figures that do not render or are not in the index:\n{}",
        bad.join("\n")
    );
}
