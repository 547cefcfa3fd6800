//! Reading the vertices of a triangle mesh: STL (binary or ASCII) and Wavefront OBJ. Only the
//! vertices are kept: the collision model takes a mesh's convex hull.

use std::path::Path;

use nalgebra::Point3;

/// Most vertices a mesh may have (a collision mesh has thousands; beyond this it is surely not
/// one, and its hull would take long).
pub const MAX_MESH_VERTICES: usize = 3_000_000;

/// The vertices of the mesh in `path` (STL or OBJ by its extension, case-insensitive), in the
/// file's units; the error says why it cannot be read.
pub fn read_mesh_vertices(path: &Path) -> Result<Vec<Point3<f64>>, String> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let bytes = std::fs::read(path).map_err(|e| format!("cannot be read: {e}"))?;
    let points = match extension.as_deref() {
        Some("stl") => stl_vertices(&bytes)?,
        Some("obj") => obj_vertices(&String::from_utf8_lossy(&bytes))?,
        _ => return Err("is neither an STL (.stl) nor an OBJ (.obj) file".to_string()),
    };
    if points.is_empty() {
        return Err("has no vertices".to_string());
    }
    if let Some(p) = points.iter().find(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(format!("has a vertex with a non-finite coordinate ({p})"));
    }
    Ok(points)
}

/// An STL file's vertices: binary when its size is that of the triangle count in its header
/// (84 + 50 n bytes), ASCII otherwise.
fn stl_vertices(bytes: &[u8]) -> Result<Vec<Point3<f64>>, String> {
    if bytes.len() >= 84 {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if count.checked_mul(50).and_then(|n| n.checked_add(84)) == Some(bytes.len()) {
            if count.saturating_mul(3) > MAX_MESH_VERTICES {
                return Err(format!("has more than {MAX_MESH_VERTICES} vertices"));
            }
            let float = |at: usize| {
                f64::from(f32::from_le_bytes([
                    bytes[at],
                    bytes[at + 1],
                    bytes[at + 2],
                    bytes[at + 3],
                ]))
            };
            let mut points = Vec::with_capacity(3 * count);
            for t in 0..count {
                // 12 bytes of normal, then three vertices of three floats, then 2 bytes.
                let start = 84 + 50 * t + 12;
                for v in 0..3 {
                    let at = start + 12 * v;
                    points.push(Point3::new(float(at), float(at + 4), float(at + 8)));
                }
            }
            return Ok(points);
        }
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        "is not an STL file: neither binary (its size does not match its triangle count) nor ASCII text"
            .to_string()
    })?;
    if !text.trim_start().starts_with("solid") {
        return Err("is not an STL file: an ASCII STL starts with 'solid'".to_string());
    }
    keyword_vertices(text, "vertex")
}

/// An OBJ file's vertices (its `v` lines; a fourth weight is ignored).
fn obj_vertices(text: &str) -> Result<Vec<Point3<f64>>, String> {
    keyword_vertices(text, "v")
}

/// The points of the lines that start with `keyword` and go on with three numbers.
fn keyword_vertices(text: &str, keyword: &str) -> Result<Vec<Point3<f64>>, String> {
    let mut points = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() == Some(keyword) {
            points.push(three(words, n + 1)?);
            if points.len() > MAX_MESH_VERTICES {
                return Err(format!("has more than {MAX_MESH_VERTICES} vertices"));
            }
        }
    }
    Ok(points)
}

fn three<'a>(mut words: impl Iterator<Item = &'a str>, line: usize) -> Result<Point3<f64>, String> {
    let mut xyz = [0.0; 3];
    for v in &mut xyz {
        *v = words
            .next()
            .and_then(|w| w.parse::<f64>().ok())
            .ok_or_else(|| format!("line {line}: a vertex needs three numbers"))?;
    }
    Ok(Point3::from(xyz))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;

    fn binary_stl(triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut bytes = vec![0u8; 80];
        bytes.extend((triangles.len() as u32).to_le_bytes());
        for t in triangles {
            bytes.extend([0u8; 12]);
            for v in t {
                for c in v {
                    bytes.extend(c.to_le_bytes());
                }
            }
            bytes.extend([0u8; 2]);
        }
        bytes
    }

    #[test]
    fn binary_and_ascii_stl_and_obj_give_the_same_vertices() {
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.5]];
        let want: Vec<Point3<f64>> = tri
            .iter()
            .map(|v| Point3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])))
            .collect();
        assert_eq!(stl_vertices(&binary_stl(&[tri])).unwrap(), want);
        let ascii = "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   \
                     vertex 0 2 0.5\n  endloop\n endfacet\nendsolid t\n";
        assert_eq!(stl_vertices(ascii.as_bytes()).unwrap(), want);
        let obj = "# t\nv 0 0 0\nv 1 0 0 1\nv 0 2 0.5\nvn 0 0 1\nf 1 2 3\n";
        assert_eq!(obj_vertices(obj).unwrap(), want);
        assert!(stl_vertices(b"not a mesh at all").is_err());
        assert!(obj_vertices("v 1 2\n").unwrap_err().contains("line 1"));
    }
}
