//! Mesh vertices from STL (binary or ASCII) and Wavefront OBJ files, for convex hulls.

use std::path::Path;

/// The vertices of a mesh file, scaled per axis. Errors say what is wrong with the file.
pub fn load_vertices(path: &Path, scale: [f64; 3]) -> Result<Vec<[f64; 3]>, String> {
    let bytes =
        std::fs::read(path).map_err(|e| format!("mesh {}: cannot read it: {e}", path.display()))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let mut v = match ext.as_deref() {
        Some("stl") => stl(&bytes),
        Some("obj") => obj(&bytes),
        _ => Err("expected an .stl or .obj file".to_string()),
    }
    .map_err(|e| format!("mesh {}: {e}", path.display()))?;
    for p in &mut v {
        for a in 0..3 {
            p[a] *= scale[a];
        }
    }
    Ok(v)
}

fn stl(bytes: &[u8]) -> Result<Vec<[f64; 3]>, String> {
    // Binary: 80-byte header, u32 count, 50 bytes per triangle. ASCII files start with
    // "solid" but so do some binary ones: the size decides.
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if bytes.len() == 84 + 50 * n {
            let f = |at: usize| {
                f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]) as f64
            };
            let mut out = Vec::with_capacity(3 * n);
            for t in 0..n {
                let base = 84 + 50 * t + 12;
                for k in 0..3 {
                    let at = base + 12 * k;
                    out.push([f(at), f(at + 4), f(at + 8)]);
                }
            }
            return Ok(out);
        }
    }
    let text = std::str::from_utf8(bytes)
        .map_err(|_| "neither a binary STL (size does not match its triangle count) nor ASCII")?;
    if !text.trim_start().starts_with("solid") {
        return Err("not an STL file: expected \"solid\" (ASCII) or a binary header".into());
    }
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        if w.next() == Some("vertex") {
            out.push(three(&mut w).ok_or(format!("line {}: expected \"vertex x y z\"", i + 1))?);
        }
    }
    Ok(out)
}

fn obj(bytes: &[u8]) -> Result<Vec<[f64; 3]>, String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "an OBJ file must be text")?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        if w.next() == Some("v") {
            out.push(three(&mut w).ok_or(format!("line {}: expected \"v x y z\"", i + 1))?);
        }
    }
    Ok(out)
}

fn three<'a>(w: &mut impl Iterator<Item = &'a str>) -> Option<[f64; 3]> {
    let mut p = [0.0; 3];
    for x in &mut p {
        *x = w.next()?.parse().ok().filter(|v: &f64| v.is_finite())?;
    }
    Some(p)
}
