//! The quadrotor's body mesh (`assets/quadrotor.obj`), read from a minimal Wavefront OBJ subset: `o`,
//! `usemtl`, `v` and triangular or polygonal `f` lines. Faces are flat-shaded.

/// One named object of the mesh, as unindexed triangles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshPart {
    /// The object name (`body`, `arms`, `motors`, `rotor1`…`rotor4`).
    pub name: String,
    /// The material name, which selects a colour.
    pub material: String,
    /// Three vertices per triangle (m, body frame).
    pub positions: Vec<[f32; 3]>,
    /// The face normal, repeated for each vertex.
    pub normals: Vec<[f32; 3]>,
}

impl MeshPart {
    /// The mean of the part's vertices.
    pub fn centroid(&self) -> [f32; 3] {
        let n = self.positions.len().max(1) as f32;
        let s = self.positions.iter().fold([0.0; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]);
        [s[0] / n, s[1] / n, s[2] / n]
    }

    /// The display colour of the part's material (sRGB).
    pub fn color(&self) -> [u8; 3] {
        match self.material.as_str() {
            "body" => [175, 180, 190],
            "arm" => [120, 124, 134],
            "motor" => [170, 120, 40],
            "rotor_front" => [230, 80, 60],
            _ => [200, 205, 215],
        }
    }
}

/// A mesh made of named parts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub parts: Vec<MeshPart>,
}

impl Mesh {
    /// The part called `name`.
    pub fn part(&self, name: &str) -> Option<&MeshPart> {
        self.parts.iter().find(|p| p.name == name)
    }

    /// The mesh turned by `deg` degrees about body z: the shipped mesh is the "+" frame (rotor 1 on +x);
    /// turned by rotor 1's arm angle it is any frame whose arms are evenly spaced (45° for "x").
    pub fn turned(mut self, deg: f64) -> Self {
        let (s, c) = (deg.to_radians().sin() as f32, deg.to_radians().cos() as f32);
        let turn = |v: &mut [f32; 3]| *v = [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]];
        for part in &mut self.parts {
            part.positions.iter_mut().for_each(turn);
            part.normals.iter_mut().for_each(turn);
        }
        self
    }

    /// The mesh arranged on the rotors of `layout` (body frame): a four-rotor frame with evenly spaced arms
    /// is the shipped mesh turned onto rotor 1's arm ([`Mesh::turned`]). Any other gets, for each rotor i,
    /// the shipped rotor 1's arm, motor and rotor turned onto the hub's direction and moved out to its
    /// distance (drawn at 0.25 m for the farthest hub, as the shipped mesh is), its rotor named `rotor{i}`.
    pub fn for_layout(&self, layout: &crate::model::frame::Layout) -> Mesh {
        if fits_turned(layout) {
            return self.clone().turned(layout.first_arm_deg());
        }
        const ARM: f32 = 0.25;
        let reach = (0..layout.count).map(|i| layout.hubs[i].0.hypot(layout.hubs[i].1)).fold(0.0, f64::max);
        // Rotor 1's share of the arms and motors parts: the triangles on +x (rotor 1's arm).
        let on_first_arm = |part: &MeshPart| -> MeshPart {
            let mut keep = MeshPart { name: part.name.clone(), material: part.material.clone(), ..Default::default() };
            for (tri, normals) in part.positions.chunks(3).zip(part.normals.chunks(3)) {
                let (x, y) = (tri.iter().map(|p| p[0]).sum::<f32>() / 3.0, tri.iter().map(|p| p[1]).sum::<f32>() / 3.0);
                if x > 0.011 && y.abs() < x {
                    keep.positions.extend_from_slice(tri);
                    keep.normals.extend_from_slice(normals);
                }
            }
            keep
        };
        let mut out = Mesh { parts: self.parts.iter().filter(|p| p.name == "body").cloned().collect() };
        let pieces: Vec<MeshPart> = ["arms", "motors", "rotor1"]
            .iter()
            .filter_map(|name| self.part(name))
            .map(|p| if p.name == "rotor1" { p.clone() } else { on_first_arm(p) })
            .collect();
        for i in 0..layout.count {
            let (x, y) = layout.hubs[i];
            let (s, c) = ((y.atan2(x)).sin() as f32, (y.atan2(x)).cos() as f32);
            let radius = if reach > 0.0 { ARM * (x.hypot(y) / reach) as f32 } else { ARM };
            for piece in &pieces {
                let mut part = piece.clone();
                let arm = piece.name == "arms";
                for v in &mut part.positions {
                    // The arm stretches to the hub; motor and rotor move out along it.
                    let along = if arm { v[0] * radius / ARM } else { v[0] + radius - ARM };
                    *v = [c * along - s * v[1], s * along + c * v[1], v[2]];
                }
                for n in &mut part.normals {
                    *n = [c * n[0] - s * n[1], s * n[0] + c * n[1], n[2]];
                }
                if piece.name == "rotor1" {
                    part.name = format!("rotor{}", i + 1);
                    // The front rotor is the shipped mesh's red one; the others are plain.
                    if i > 0 {
                        part.material = self.part("rotor2").map_or(part.material.clone(), |r| r.material.clone());
                    }
                }
                out.parts.push(part);
            }
        }
        out
    }

    /// All triangles with their colours, in one list.
    pub fn triangles(&self) -> impl Iterator<Item = ([f32; 3], [f32; 3], [u8; 3])> + '_ {
        self.parts.iter().flat_map(|p| {
            let c = p.color();
            p.positions.iter().zip(&p.normals).map(move |(v, n)| (*v, *n, c))
        })
    }
}

/// True when the shipped mesh fits `layout` turned onto rotor 1's arm: four rotors on arms 90° apart at
/// one distance, numbered clockwise.
pub fn fits_turned(layout: &crate::model::frame::Layout) -> bool {
    layout.count == 4 && {
        let first = layout.first_arm_deg().to_radians();
        let reach = layout.hubs[0].0.hypot(layout.hubs[0].1);
        (0..4).all(|i| {
            let angle = first - std::f64::consts::FRAC_PI_2 * i as f64;
            let (x, y) = layout.hubs[i];
            (x - reach * angle.cos()).abs() < 1e-9 * reach.max(1.0)
                && (y - reach * angle.sin()).abs() < 1e-9 * reach.max(1.0)
        })
    }
}

/// The quadrotor mesh shipped in `assets/`, built into the binary.
pub fn quadrotor() -> Mesh {
    parse_obj(include_str!("../../assets/quadrotor.obj")).expect("the shipped quadrotor mesh parses")
}

/// Parses the OBJ subset described in the module docs.
pub fn parse_obj(text: &str) -> Result<Mesh, String> {
    let mut vertices: Vec<[f32; 3]> = Vec::new();
    let mut mesh = Mesh::default();
    let mut current = MeshPart { name: "default".into(), material: "default".into(), ..Default::default() };
    for (line_no, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("o") | Some("g") => {
                if !current.positions.is_empty() {
                    mesh.parts.push(std::mem::take(&mut current));
                }
                current.name = words.next().unwrap_or("unnamed").to_string();
                current.material = "default".into();
            }
            Some("usemtl") => current.material = words.next().unwrap_or("default").to_string(),
            Some("v") => {
                let v: Vec<f32> = words
                    .take(3)
                    .map(str::parse)
                    .collect::<Result<_, _>>()
                    .map_err(|e| format!("line {}: bad vertex: {e}", line_no + 1))?;
                if v.len() != 3 {
                    return Err(format!("line {}: a vertex needs three coordinates", line_no + 1));
                }
                vertices.push([v[0], v[1], v[2]]);
            }
            Some("f") => {
                let idx: Vec<usize> = words
                    .map(|w| {
                        let i: isize = w.split('/').next().unwrap_or("").parse().map_err(|_| w.to_string())?;
                        let n = vertices.len() as isize;
                        let i = if i < 0 { n + i } else { i - 1 };
                        if (0..n).contains(&i) { Ok(i as usize) } else { Err(w.to_string()) }
                    })
                    .collect::<Result<_, String>>()
                    .map_err(|w| format!("line {}: bad face index `{w}`", line_no + 1))?;
                if idx.len() < 3 {
                    return Err(format!("line {}: a face needs three vertices", line_no + 1));
                }
                for k in 1..idx.len() - 1 {
                    let (a, b, c) = (vertices[idx[0]], vertices[idx[k]], vertices[idx[k + 1]]);
                    let n = face_normal(a, b, c);
                    current.positions.extend([a, b, c]);
                    current.normals.extend([n, n, n]);
                }
            }
            _ => {}
        }
    }
    if !current.positions.is_empty() {
        mesh.parts.push(current);
    }
    Ok(mesh)
}

fn face_normal(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> [f32; 3] {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-12);
    [n[0] / len, n[1] / len, n[2] / len]
}
