//! XML PolyData (`.vtp`): the membrane as a triangulated surface with per-point data.

use super::{
    check_arrays, vtkfile_open, write_array, write_point_data, AsXyz, DataArray, VtkError,
};
use std::path::Path;

/// Writes a triangulated surface with per-point data, binary encoding.
pub(crate) fn write_vtp<P: AsXyz>(
    path: &Path,
    points: &[P],
    triangles: &[[u32; 3]],
    point_data: &[DataArray],
) -> Result<(), VtkError> {
    let n = points.len();
    check_arrays(path, n, point_data)?;
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&v) = tri.iter().find(|&&v| v as usize >= n) {
            return Err(VtkError::BadTriangle {
                path: path.to_owned(),
                triangle: t,
                vertex: v,
                n_points: n,
            });
        }
    }
    crate::io::replace_file(path, |w| {
        write!(w, "<?xml version=\"1.0\"?>\n{}\n", vtkfile_open("PolyData"))?;
        writeln!(w, "  <PolyData>")?;
        writeln!(
            w,
            "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
            triangles.len()
        )?;
        write_point_data(w, point_data)?;
        writeln!(w, "      <Points>")?;
        let xyz = points.iter().flat_map(|p| p.xyz());
        write_array(w, None, 3, 3 * n, xyz)?;
        writeln!(w, "      </Points>")?;
        writeln!(w, "      <Polys>")?;
        let conn = triangles.iter().flatten().map(|&v| i64::from(v));
        write_array(w, Some("connectivity"), 1, 3 * triangles.len(), conn)?;
        let offsets = (1..=triangles.len() as i64).map(|k| 3 * k);
        write_array(w, Some("offsets"), 1, triangles.len(), offsets)?;
        writeln!(w, "      </Polys>")?;
        writeln!(w, "    </Piece>\n  </PolyData>\n</VTKFile>")
    })
    .map_err(|source| VtkError::Io {
        path: path.to_owned(),
        source,
    })
}
