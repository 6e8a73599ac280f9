//! XML ImageData (`.vti`): the lattice as a uniform grid with per-point data.

use super::{check_arrays, vtkfile_open, write_point_data, DataArray, VtkError};
use crate::io::Shortest;
use std::path::Path;

/// Writes a uniform grid of `dims` points (x fastest: value index `i + nx*(j + ny*k)`), binary.
pub(crate) fn write_vti(
    path: &Path,
    dims: [usize; 3],
    origin: [f64; 3],
    spacing: [f64; 3],
    point_data: &[DataArray],
) -> Result<(), VtkError> {
    if dims.contains(&0) {
        return Err(VtkError::BadGrid {
            path: path.to_owned(),
            detail: format!("grid dimensions {dims:?} must all be at least 1"),
        });
    }
    let n = dims
        .iter()
        .try_fold(1usize, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| VtkError::BadGrid {
            path: path.to_owned(),
            detail: format!("grid dimensions {dims:?} overflow"),
        })?;
    check_arrays(path, n, point_data)?;
    let extent = format!("0 {} 0 {} 0 {}", dims[0] - 1, dims[1] - 1, dims[2] - 1);
    let triple = |v: [f64; 3]| format!("{} {} {}", Shortest(v[0]), Shortest(v[1]), Shortest(v[2]));
    crate::io::replace_file(path, |w| {
        write!(
            w,
            "<?xml version=\"1.0\"?>\n{}\n",
            vtkfile_open("ImageData")
        )?;
        writeln!(
            w,
            "  <ImageData WholeExtent=\"{extent}\" Origin=\"{}\" Spacing=\"{}\">",
            triple(origin),
            triple(spacing)
        )?;
        writeln!(w, "    <Piece Extent=\"{extent}\">")?;
        write_point_data(w, point_data)?;
        writeln!(w, "      <CellData>\n      </CellData>")?;
        writeln!(w, "    </Piece>\n  </ImageData>\n</VTKFile>")
    })
    .map_err(|source| VtkError::Io {
        path: path.to_owned(),
        source,
    })
}
