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

    /// All triangles with their colours, in one list.
    pub fn triangles(&self) -> impl Iterator<Item = ([f32; 3], [f32; 3], [u8; 3])> + '_ {
        self.parts.iter().flat_map(|p| {
            let c = p.color();
            p.positions.iter().zip(&p.normals).map(move |(v, n)| (*v, *n, c))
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
