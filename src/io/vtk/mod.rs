//! XML VTK writers: PolyData (`.vtp`) for the membrane, ImageData (`.vti`) for the lattice,
//! and a `.pvd` collection ParaView opens as a time series.
//!
//! Arrays are written inline in binary as VTK does without a compressor: one base64 stream of
//! a `UInt64` byte count (`header_type="UInt64"`) followed by the little-endian values. Legacy
//! `.vtk` is not written: inside a `.pvd` it loads with zero points in ParaView 5.11
//! (shared/FACTS.md). Every file is written through [`super::atomic_write_with`], streaming, so
//! a lattice array is never copied whole.
//!
//! One file per format: [`polydata`] (`.vtp`), [`image`] (`.vti`), [`pvd`] (the collection
//! and the little XML reading it needs); the base64 stream encoder in `base64`.

use nalgebra::{Point3, Vector3};
use std::borrow::Cow;
use std::io::Write;
use std::path::{Path, PathBuf};

mod base64;
pub(crate) mod image;
pub(crate) mod polydata;
pub(crate) mod pvd;

pub(crate) use image::write_vti;
pub(crate) use polydata::write_vtp;
pub(crate) use pvd::Pvd;

/// Anything with three coordinates.
pub(crate) trait AsXyz {
    fn xyz(&self) -> [f64; 3];
}
impl AsXyz for [f64; 3] {
    fn xyz(&self) -> [f64; 3] {
        *self
    }
}
impl AsXyz for Vector3<f64> {
    fn xyz(&self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
}
impl AsXyz for Point3<f64> {
    fn xyz(&self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
}

/// One point-data array: `values.len() == n_points * components`, components interleaved
/// (`x0 y0 z0 x1 ...` for vectors). Borrows when it can.
#[derive(Debug, Clone)]
pub(crate) struct DataArray<'a> {
    pub name: String,
    pub components: usize,
    pub values: Cow<'a, [f64]>,
}

impl<'a> DataArray<'a> {
    pub fn new(
        name: impl Into<String>,
        components: usize,
        values: impl Into<Cow<'a, [f64]>>,
    ) -> Self {
        DataArray {
            name: name.into(),
            components,
            values: values.into(),
        }
    }
    /// One value per point.
    #[cfg(test)]
    pub(crate) fn scalars(name: impl Into<String>, values: &'a [f64]) -> Self {
        Self::new(name, 1, values)
    }
    /// Three values per point, borrowed.
    #[cfg(test)]
    pub(crate) fn vectors(name: impl Into<String>, values: &'a [[f64; 3]]) -> Self {
        Self::new(name, 3, values.as_flattened())
    }
    /// Three values per point from `Vector3`s or the like (copied once).
    pub(crate) fn vectors_from<P: AsXyz>(
        name: impl Into<String>,
        values: &[P],
    ) -> DataArray<'static> {
        let flat: Vec<f64> = values.iter().flat_map(|v| v.xyz()).collect();
        DataArray::new(name, 3, flat)
    }
}

#[derive(Debug, thiserror::Error)]
pub(crate) enum VtkError {
    #[error("VTK file {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("VTK file {}: array {array:?} has {found} values, expected {expected} (points x components)", path.display())]
    Shape {
        path: PathBuf,
        array: String,
        expected: usize,
        found: usize,
    },
    #[error("VTK file {}: triangle {triangle} refers to point {vertex}, but there are {n_points} points", path.display())]
    BadTriangle {
        path: PathBuf,
        triangle: usize,
        vertex: u32,
        n_points: usize,
    },
    #[error("VTK file {}: {detail}", path.display())]
    BadGrid { path: PathBuf, detail: String },
    #[error("collection {} cannot be read: {detail}", path.display())]
    BadPvd { path: PathBuf, detail: String },
}

pub(super) fn vtkfile_open(kind: &str) -> String {
    format!("<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">")
}

pub(super) fn check_arrays(
    path: &Path,
    n_points: usize,
    arrays: &[DataArray],
) -> Result<(), VtkError> {
    for a in arrays {
        let expected = n_points * a.components;
        if a.components == 0 || a.values.len() != expected {
            return Err(VtkError::Shape {
                path: path.to_owned(),
                array: a.name.clone(),
                expected,
                found: a.values.len(),
            });
        }
    }
    Ok(())
}

pub(super) fn write_point_data(w: &mut dyn Write, arrays: &[DataArray]) -> std::io::Result<()> {
    writeln!(w, "      <PointData>")?;
    for a in arrays {
        let values = a.values.iter().copied();
        write_array(w, Some(&a.name), a.components, a.values.len(), values)?;
    }
    writeln!(w, "      </PointData>")
}

/// A value VTK stores in 8 bytes.
trait Word: Copy {
    const VTK_TYPE: &'static str;
    fn le_bytes(self) -> [u8; 8];
}
impl Word for f64 {
    const VTK_TYPE: &'static str = "Float64";
    fn le_bytes(self) -> [u8; 8] {
        self.to_le_bytes()
    }
}
impl Word for i64 {
    const VTK_TYPE: &'static str = "Int64";
    fn le_bytes(self) -> [u8; 8] {
        self.to_le_bytes()
    }
}

fn write_array<T: Word>(
    w: &mut dyn Write,
    name: Option<&str>,
    components: usize,
    len: usize,
    values: impl Iterator<Item = T>,
) -> std::io::Result<()> {
    write!(w, "        <DataArray type=\"{}\"", T::VTK_TYPE)?;
    if let Some(name) = name {
        write!(w, " Name=\"{}\"", xml_escape(name))?;
    }
    if components != 1 {
        write!(w, " NumberOfComponents=\"{components}\"")?;
    }
    write!(w, " format=\"binary\">\n          ")?;
    let mut b64 = base64::Writer::new(w);
    b64.push(&((len * 8) as u64).to_le_bytes())?;
    for v in values {
        b64.push(&v.le_bytes())?;
    }
    b64.finish()?;
    writeln!(w, "\n        </DataArray>")
}

pub(super) fn xml_escape(s: &str) -> Cow<'_, str> {
    if !s.contains(['&', '<', '>', '"', '\'']) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

#[cfg(test)]
mod tests {
    use super::pvd::attribute;
    use super::*;
    use crate::io::testutil::scratch;

    /// One `<DataArray ...>body</DataArray>` found by a plain text scan.
    struct Parsed {
        attrs: String,
        body: String,
    }

    fn arrays(xml: &str) -> Vec<Parsed> {
        xml.split("<DataArray")
            .skip(1)
            .map(|chunk| {
                let (attrs, rest) = chunk.split_once('>').unwrap();
                let body = rest.split("</DataArray>").next().unwrap();
                Parsed {
                    attrs: format!(" {attrs}"),
                    body: body.trim().to_owned(),
                }
            })
            .collect()
    }

    /// Decodes a binary array: checks the UInt64 header against the payload, returns words.
    fn binary_words(a: &Parsed) -> Vec<[u8; 8]> {
        assert_eq!(attribute(&a.attrs, "format").as_deref(), Some("binary"));
        let bytes = base64::decode(&a.body);
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        assert_eq!(n, bytes.len() - 8, "header byte count");
        bytes[8..]
            .chunks(8)
            .map(|c| c.try_into().unwrap())
            .collect()
    }

    fn f64s(a: &Parsed) -> Vec<f64> {
        binary_words(a)
            .into_iter()
            .map(f64::from_le_bytes)
            .collect()
    }

    fn i64s(a: &Parsed) -> Vec<i64> {
        binary_words(a)
            .into_iter()
            .map(i64::from_le_bytes)
            .collect()
    }

    fn tetra() -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
        let p = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(0.0, 0.0, -1.5e-7),
        ];
        (p, vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        let enc = |s: &[u8]| {
            let mut out = Vec::new();
            let mut w = base64::Writer::new(&mut out);
            // Split pushes exercise the carry between calls.
            for b in s.chunks(2) {
                w.push(b).unwrap();
            }
            w.finish().unwrap();
            String::from_utf8(out).unwrap()
        };
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(enc(plain.as_bytes()), coded);
            assert_eq!(base64::decode(coded), plain.as_bytes());
        }
        let long: Vec<u8> = (0..200_000u32).map(|i| (i * 7 % 251) as u8).collect();
        assert_eq!(base64::decode(&enc(&long)), long);
    }

    #[test]
    fn vtp_binary_round_trip() {
        let dir = scratch("vtp");
        let p = dir.join("capsule.vtp");
        let (pts, tris) = tetra();
        let force: Vec<[f64; 3]> = (0..4)
            .map(|i| [i as f64, -0.0, f64::from_bits(1)])
            .collect();
        let energy = [0.5, 1.5, 2.5, f64::NAN];
        let data = [
            DataArray::vectors("force", &force),
            DataArray::scalars("energy <J>", &energy),
            DataArray::vectors_from("position", &pts),
        ];
        write_vtp(&p, &pts, &tris, &data).unwrap();
        let xml = std::fs::read_to_string(&p).unwrap();
        assert!(xml.contains("header_type=\"UInt64\"") && xml.contains("type=\"PolyData\""));
        assert!(xml.contains("NumberOfPoints=\"4\"") && xml.contains("NumberOfPolys=\"4\""));
        let a = arrays(&xml);
        assert_eq!(a.len(), 6);
        assert_eq!(attribute(&a[0].attrs, "Name").as_deref(), Some("force"));
        assert_eq!(
            attribute(&a[0].attrs, "NumberOfComponents").as_deref(),
            Some("3")
        );
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&f64s(&a[0])), bits(force.as_flattened()));
        assert_eq!(
            attribute(&a[1].attrs, "Name").as_deref(),
            Some("energy <J>")
        );
        assert_eq!(bits(&f64s(&a[1])), bits(&energy));
        let flat: Vec<f64> = pts.iter().flat_map(AsXyz::xyz).collect();
        assert_eq!(f64s(&a[2]), flat);
        assert_eq!(attribute(&a[3].attrs, "type").as_deref(), Some("Float64"));
        assert_eq!(f64s(&a[3]), flat, "points");
        assert_eq!(
            attribute(&a[4].attrs, "Name").as_deref(),
            Some("connectivity")
        );
        let conn: Vec<i64> = tris.iter().flatten().map(|&v| v as i64).collect();
        assert_eq!(i64s(&a[4]), conn);
        assert_eq!(i64s(&a[5]), vec![3, 6, 9, 12]);
    }

    #[test]
    fn vti_layout_and_values() {
        let dir = scratch("vti");
        let p = dir.join("lattice.vti");
        let dims = [3, 2, 4];
        let n = 24;
        // x fastest: value = i + 10 j + 100 k identifies the node.
        let rho: Vec<f64> = (0..n)
            .map(|m| (m % 3 + 10 * (m / 3 % 2) + 100 * (m / 6)) as f64)
            .collect();
        let u: Vec<f64> = (0..3 * n).map(|m| m as f64 * 0.25).collect();
        let data = [
            DataArray::scalars("rho", &rho),
            DataArray::new("u", 3, &u[..]),
        ];
        write_vti(&p, dims, [0.5, 0.0, -1.0], [1.0, 1.0, 0.5], &data).unwrap();
        let xml = std::fs::read_to_string(&p).unwrap();
        assert!(xml.contains("WholeExtent=\"0 2 0 1 0 3\""), "{xml}");
        assert!(xml.contains("Origin=\"0.5 0 -1\"") && xml.contains("Spacing=\"1 1 0.5\""));
        let a = arrays(&xml);
        assert_eq!(f64s(&a[0]), rho);
        assert_eq!(f64s(&a[0])[1 + 3 + 6 * 2], 1.0 + 10.0 + 200.0);
        assert_eq!(f64s(&a[1]), u);
    }

    #[test]
    fn shape_and_index_errors_name_file_and_array() {
        let dir = scratch("vtk-errors");
        let p = dir.join("bad.vtp");
        let (pts, tris) = tetra();
        let short = [1.0, 2.0];
        let err = write_vtp(&p, &pts, &tris, &[DataArray::scalars("kappa", &short)]).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("bad.vtp") && msg.contains("kappa") && msg.contains('4'),
            "{msg}"
        );
        let err = write_vtp(&p, &pts, &[[0, 1, 4]], &[]).unwrap_err();
        assert!(
            matches!(err, VtkError::BadTriangle { vertex: 4, .. }),
            "{err}"
        );
        let err = write_vti(&dir.join("g.vti"), [2, 0, 2], [0.0; 3], [1.0; 3], &[]).unwrap_err();
        assert!(matches!(err, VtkError::BadGrid { .. }), "{err}");
        assert!(!p.exists(), "nothing written on a refused call");
    }

    #[test]
    fn pvd_add_load_truncate() {
        let dir = scratch("pvd");
        let p = dir.join("capsule.pvd");
        let mut pvd = Pvd::new(&p);
        pvd.write().unwrap();
        assert!(Pvd::load(&p).unwrap().entries().is_empty());
        let times = [0.0, 0.1, 0.2, 0.30000000000000004, 1e-9];
        for (k, &t) in times.iter().enumerate() {
            pvd.add(t, &format!("vtk/capsule_{k:06}.vtp")).unwrap();
            // Every intermediate state on disk is a complete collection.
            assert_eq!(Pvd::load(&p).unwrap().entries(), pvd.entries());
        }
        let mut back = Pvd::load(&p).unwrap();
        assert_eq!(
            back.entries()[3].time.to_bits(),
            0.30000000000000004f64.to_bits()
        );
        back.add(0.1, "vtk/capsule_000001.vtp").unwrap();
        assert_eq!(
            back.entries().len(),
            times.len(),
            "re-adding a file does not duplicate it"
        );
        back.truncate_after(0.2).unwrap();
        let files: Vec<_> = Pvd::load(&p)
            .unwrap()
            .entries()
            .iter()
            .map(|e| e.file.clone())
            .collect();
        assert_eq!(
            files,
            [
                "vtk/capsule_000000.vtp",
                "vtk/capsule_000001.vtp",
                "vtk/capsule_000002.vtp",
                "vtk/capsule_000004.vtp"
            ]
        );
    }

    #[test]
    fn pvd_load_errors() {
        let dir = scratch("pvd-bad");
        let p = dir.join("x.pvd");
        assert!(matches!(Pvd::load(&p), Err(VtkError::Io { .. })));
        std::fs::write(
            &p,
            "<VTKFile type=\"Collection\"><DataSet timestep=\"abc\" file=\"a.vtp\"/>",
        )
        .unwrap();
        let err = Pvd::load(&p).unwrap_err();
        assert!(
            err.to_string().contains("x.pvd") && err.to_string().contains("abc"),
            "{err}"
        );
        std::fs::write(&p, "hello").unwrap();
        assert!(matches!(Pvd::load(&p), Err(VtkError::BadPvd { .. })));
    }

    /// An independent reader: Python's XML parser and base64 (skipped without python3).
    #[test]
    fn python_reads_binary_arrays() {
        let ok = std::process::Command::new("python3")
            .args(["-c", "import xml.etree.ElementTree, base64, struct"])
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            eprintln!("python3 not available; skipped");
            return;
        }
        let dir = scratch("vtk-python");
        let p = dir.join("c.vtp");
        let (pts, tris) = tetra();
        let e = [0.25, -1.0, 3.0, 1e300];
        write_vtp(&p, &pts, &tris, &[DataArray::scalars("e", &e)]).unwrap();
        let script = r#"
import sys, base64, struct, xml.etree.ElementTree as ET
root = ET.parse(sys.argv[1]).getroot()
assert root.get("header_type") == "UInt64"
for a in root.iter("DataArray"):
    raw = base64.b64decode(a.text.strip())
    (n,) = struct.unpack("<Q", raw[:8])
    assert n == len(raw) - 8, (n, len(raw))
    fmt = "d" if a.get("type") == "Float64" else "q"
    vals = struct.unpack("<%d%s" % (n // 8, fmt), raw[8:])
    print(a.get("Name") or "points", " ".join(repr(v) for v in vals))
"#;
        let out = std::process::Command::new("python3")
            .arg("-c")
            .arg(script)
            .arg(&p)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8(out.stdout).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "e 0.25 -1.0 3.0 1e+300");
        assert!(lines[1].starts_with("points 0.0 0.0 0.0 1.0 0.0 0.0"));
        assert_eq!(lines[2], "connectivity 0 2 1 0 1 3 1 2 3 0 3 2");
        assert_eq!(lines[3], "offsets 3 6 9 12");
    }

    /// ParaView 5.11 itself opens the files (`cargo test --release --lib io::vtk -- --ignored`;
    /// needs `pvbatch` and `xvfb-run`, skipped without them). Artifacts stay in
    /// `target/verification/io-paraview/`.
    #[test]
    #[ignore]
    fn paraview_opens_vtp_vti_and_pvd() {
        let have = |tool: &str| {
            std::process::Command::new("which")
                .arg(tool)
                .output()
                .is_ok_and(|o| o.status.success())
        };
        if !have("pvbatch") || !have("xvfb-run") {
            eprintln!("pvbatch or xvfb-run missing; skipped");
            return;
        }
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("target/verification/io-paraview");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("vtk")).unwrap();
        let (pts, tris) = tetra();
        let mut capsule = Pvd::new(dir.join("capsule.pvd"));
        let mut lattice = Pvd::new(dir.join("lattice.pvd"));
        for k in 0..3 {
            let moved: Vec<Vector3<f64>> = pts.iter().map(|p| p * (1.0 + k as f64)).collect();
            let e = [k as f64; 4];
            let f = DataArray::vectors_from("force", &moved);
            let file = format!("vtk/capsule_{k}.vtp");
            write_vtp(
                &dir.join(&file),
                &moved,
                &tris,
                &[DataArray::scalars("energy", &e), f],
            )
            .unwrap();
            capsule.add(0.5 * k as f64, &file).unwrap();
            let rho: Vec<f64> = (0..60).map(|m| m as f64 + k as f64).collect();
            let u = vec![0.125; 180];
            let file = format!("vtk/lattice_{k}.vti");
            let data = [DataArray::scalars("rho", &rho), DataArray::new("u", 3, u)];
            write_vti(&dir.join(&file), [5, 4, 3], [0.0; 3], [1.0; 3], &data).unwrap();
            lattice.add(0.5 * k as f64, &file).unwrap();
        }
        let script = r#"
import sys
from paraview.simple import OpenDataFile, UpdatePipeline
for name in ["capsule.pvd", "lattice.pvd"]:
    r = OpenDataFile(sys.argv[1] + "/" + name)
    times = list(r.TimestepValues)
    r.UpdatePipeline(times[-1])
    d = r.GetDataInformation()
    arrays = sorted(r.PointData.keys())
    rng = r.PointData[arrays[0]].GetRange()
    print("RESULT", name, d.GetNumberOfPoints(), d.GetNumberOfCells(), ",".join(arrays), times, rng)
"#;
        std::fs::write(dir.join("check.py"), script).unwrap();
        let out = std::process::Command::new("xvfb-run")
            .args(["-a", "pvbatch"])
            .arg(dir.join("check.py"))
            .arg(&dir)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        let results: Vec<&str> = text.lines().filter(|l| l.starts_with("RESULT")).collect();
        assert_eq!(
            results,
            [
                "RESULT capsule.pvd 4 4 energy,force [0.0, 0.5, 1.0] (2.0, 2.0)",
                "RESULT lattice.pvd 60 24 rho,u [0.0, 0.5, 1.0] (2.0, 61.0)",
            ],
            "stdout: {text}\nstderr: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    /// Timing of a 128^3 lattice with density and velocity (`--ignored --nocapture`).
    #[test]
    #[ignore]
    fn speed_vti_128() {
        let dir = scratch("vti-speed");
        let n = 128 * 128 * 128;
        let rho: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 * 1e-9).collect();
        let u: Vec<f64> = (0..3 * n).map(|i| i as f64 * 1e-12).collect();
        let data = [
            DataArray::scalars("rho", &rho),
            DataArray::new("u", 3, &u[..]),
        ];
        let p = dir.join("l.vti");
        let t = std::time::Instant::now();
        write_vti(&p, [128; 3], [0.0; 3], [1.0; 3], &data).unwrap();
        let dt = t.elapsed().as_secs_f64();
        let mb = std::fs::metadata(&p).unwrap().len() as f64 / 1e6;
        println!(
            "vti 128^3 rho+u: {mb:.0} MB on disk ({:.0} MB raw) in {dt:.2} s",
            (4 * n * 8) as f64 / 1e6
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
