//! MGF (the Materials and Geometry Format of RenderPark and of Radiance's `rad2mgf`): the subset
//! radiosity scenes use.
//!
//! Read: objects (`o`, nested names joined by `.`), vertices (`v`, `p`; normals `n` only orient
//! rings), faces (`f`), materials (`m`) with their colours (`c`, `cxy`; a spectrum `cspec` or a
//! colour temperature `cct` is read as neutral), diffuse reflectance `rd` and emittance `ed`,
//! transforms (`xf` with `-t -rx -ry -rz -s -mx -my -mz -i -a`, applied to vertices where they are
//! used, as MGF says), includes (`i`, with a transform), and the primitives `sph`, `cyl`, `cone`,
//! `ring` and `prism`, tessellated. Units: MGF's lengths are metres, its z is up (turned to
//! grouprad's y up), its `ed` is luminous exitance in lm/m², read as radiosity `ed / 179` W/m²
//! (179 lm/W, Radiance's efficacy of white light); colours are converted from CIE xy with the
//! sRGB primaries, balanced to MGF's equal-energy
//! white so that a grey stays grey. Specular and transmitted parts (`rs`, `ts`, `td`), two
//! sided materials (MGF's default) and entities grouprad does not model (`torus`, `ies`) are
//! named in one warning, and statements of no MGF entity are passed over with another. Errors
//! name the file and the line.

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};

use super::{MAX_REFLECTANCE, Material, MeshBuilder, MeshSettings, Scene, SceneError, capped_reflectance};

/// Luminous efficacy of white light (lm/W): `ed / WHITE_EFFICACY` is radiosity in W/m².
pub const WHITE_EFFICACY: f32 = 179.0;

/// Segments around a tessellated sphere, cylinder, cone or ring (a sphere has half as many
/// bands from pole to pole).
pub const SEGMENTS: usize = 16;

/// MGF's z is up (as Radiance's), grouprad's y: a quarter turn about x, `(x, y, z) -> (x, z, -y)`.
const Z_UP_TO_Y_UP: Mat4 =
    Mat4::from_cols_array(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);

/// Includes deeper than this are refused (a file that includes itself).
const MAX_INCLUDE_DEPTH: usize = 32;

/// One statement: its words, and where it stands.
struct Statement {
    file: std::rc::Rc<PathBuf>,
    line: usize,
    words: Vec<String>,
}

impl Statement {
    fn error(&self, message: impl Into<String>) -> SceneError {
        SceneError::Malformed { path: self.file.to_path_buf(), line: self.line, message: message.into() }
    }

    fn number(&self, i: usize) -> Result<f32, SceneError> {
        let word = self.words.get(i).ok_or_else(|| self.error(format!("'{}' wants more arguments", self.words[0])))?;
        word.parse::<f32>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.error(format!("'{word}' is not a number")))
    }
}

/// The statements of a file: comments dropped, lines ending in `\` joined to the next.
fn read_statements(path: &Path) -> Result<Vec<Statement>, SceneError> {
    let bytes = std::fs::read(path).map_err(|error| SceneError::Io { path: path.to_path_buf(), error })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let line = e.as_bytes()[..e.utf8_error().valid_up_to()].iter().filter(|&&b| b == b'\n').count() + 1;
        SceneError::NotUtf8 { path: path.to_path_buf(), line }
    })?;
    let file = std::rc::Rc::new(path.to_path_buf());
    let mut out = Vec::new();
    let mut pending: Option<(usize, String)> = None;
    for (i, line) in text.lines().enumerate() {
        let (start, mut joined) = pending.take().unwrap_or((i + 1, String::new()));
        let line = line.split('#').next().unwrap_or_default();
        if let Some(body) = line.trim_end().strip_suffix('\\') {
            joined.push_str(body);
            joined.push(' ');
            pending = Some((start, joined));
            continue;
        }
        joined.push_str(line);
        let words: Vec<String> = joined.split_whitespace().map(str::to_owned).collect();
        if !words.is_empty() {
            out.push(Statement { file: file.clone(), line: start, words });
        }
    }
    Ok(out)
}

/// A colour context: chromaticity.
#[derive(Clone, Copy)]
struct Colour {
    x: f32,
    y: f32,
}

impl Colour {
    const NEUTRAL: Colour = Colour { x: 1.0 / 3.0, y: 1.0 / 3.0 };

    /// Linear RGB of luminance `luminance` in this chromaticity.
    fn rgb(self, luminance: f32) -> Vec3 {
        let xyz = |x: f32, y: f32| Vec3::new(x / y, 1.0, (1.0 - x - y) / y);
        // XYZ to linear sRGB (IEC 61966-2-1).
        let to_rgb = |c: Vec3| {
            Vec3::new(
                3.2406 * c.x - 1.5372 * c.y - 0.4986 * c.z,
                -0.9689 * c.x + 1.8758 * c.y + 0.0415 * c.z,
                0.0557 * c.x - 0.2040 * c.y + 1.0570 * c.z,
            )
        };
        let white = to_rgb(xyz(Colour::NEUTRAL.x, Colour::NEUTRAL.y));
        (to_rgb(xyz(self.x, self.y)) / white).max(Vec3::ZERO) * luminance
    }
}

/// A material context as MGF builds it.
#[derive(Clone, Copy)]
struct MgfMaterial {
    colour: Colour,
    reflectance: Vec3,
    emission: Vec3,
    one_sided: bool,
}

impl Default for MgfMaterial {
    fn default() -> Self {
        MgfMaterial { colour: Colour::NEUTRAL, reflectance: Vec3::ZERO, emission: Vec3::ZERO, one_sided: false }
    }
}

#[derive(Clone, Copy, Default)]
struct Vertex {
    point: Vec3,
    normal: Vec3,
}

struct Reader {
    builder: MeshBuilder,
    vertices: HashMap<String, Vertex>,
    /// The vertex being defined (`v NAME =`), which `p` and `n` set.
    vertex: Option<String>,
    colours: HashMap<String, Colour>,
    /// The named colour being set (`c NAME =`), which `cxy` changes.
    current_colour: Option<String>,
    materials: HashMap<String, MgfMaterial>,
    /// The material in use, and whether it is the unnamed one.
    material: (String, MgfMaterial),
    objects: Vec<String>,
    transform: Mat4,
    dropped: BTreeSet<String>,
    two_sided: BTreeSet<String>,
    default_object: String,
    /// Statements of entities MGF does not define, and the first of them.
    unknown: usize,
    first_unknown: Option<String>,
}

/// Reads an MGF file (and those it includes) into a scene.
pub fn load(path: &Path, settings: &MeshSettings) -> Result<Scene, SceneError> {
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    let mut reader = Reader {
        builder: MeshBuilder::new(name.clone()),
        vertices: HashMap::new(),
        vertex: None,
        colours: HashMap::new(),
        current_colour: None,
        materials: HashMap::new(),
        material: (String::new(), MgfMaterial::default()),
        objects: Vec::new(),
        transform: Z_UP_TO_Y_UP,
        dropped: BTreeSet::new(),
        two_sided: BTreeSet::new(),
        default_object: name,
        unknown: 0,
        first_unknown: None,
    };
    let statements = read_statements(path)?;
    reader.run(&statements, path, 0)?;
    let mut builder = reader.builder;
    if !reader.two_sided.is_empty() {
        let names: Vec<&str> = reader.two_sided.iter().map(String::as_str).take(4).collect();
        let more = reader.two_sided.len().saturating_sub(names.len());
        let more = if more > 0 { format!(" and {more} more") } else { String::new() };
        reader.dropped.insert(format!(
            "the back sides of two-sided materials ({}{more}): each face keeps its front, the side its vertices run counter-clockwise around",
            names.join(", ")
        ));
    }
    if let Some(first) = &reader.first_unknown {
        builder.warn(format!("passed over {} statement(s) of no MGF entity, the first {first}", reader.unknown));
    }
    if !reader.dropped.is_empty() {
        let dropped: Vec<&str> = reader.dropped.iter().map(String::as_str).collect();
        builder.warn(format!("{}: a diffuse model keeps none of: {}", path.display(), dropped.join("; ")));
    }
    builder.build(settings).map_err(|e| e.at(path))
}

impl Reader {
    fn run(&mut self, statements: &[Statement], path: &Path, depth: usize) -> Result<(), SceneError> {
        let mut i = 0;
        while i < statements.len() {
            let s = &statements[i];
            let word = s.words[0].as_str();
            if word != "p" && word != "n" {
                self.vertex = None;
            }
            match word {
                "xf" if s.words.len() > 1 => {
                    // The context runs to its matching `xf`, or to the end of the file.
                    let mut open = 1;
                    let mut end = i + 1;
                    while end < statements.len() {
                        let w = &statements[end].words;
                        if w[0] == "xf" {
                            open += if w.len() > 1 { 1 } else { -1 };
                            if open == 0 {
                                break;
                            }
                        }
                        end += 1;
                    }
                    self.transformed(s, &s.words[1..], &statements[i + 1..end.min(statements.len())], path, depth)?;
                    i = end + 1;
                    continue;
                }
                "xf" => return Err(s.error("'xf' ends a transform that was never begun")),
                "i" => {
                    let name = s.words.get(1).ok_or_else(|| s.error("'i' wants a file name"))?;
                    if depth >= MAX_INCLUDE_DEPTH {
                        return Err(s.error(format!("includes nest deeper than {MAX_INCLUDE_DEPTH}")));
                    }
                    let file = path.parent().unwrap_or(Path::new("")).join(name);
                    // A file that cannot be read is named with the line that includes it.
                    let included =
                        read_statements(&file).map_err(|e| s.error(format!("in the file it includes: {e}")))?;
                    if s.words.len() > 2 {
                        self.transformed(s, &s.words[2..], &included, &file, depth + 1)?;
                    } else {
                        let saved = self.transform;
                        self.run(&included, &file, depth + 1)?;
                        self.transform = saved;
                    }
                }
                _ => self.statement(s)?,
            }
            i += 1;
        }
        Ok(())
    }

    /// Runs `body` under the transform `args` of statement `s` (once, or once per instance of
    /// an array).
    fn transformed(
        &mut self,
        s: &Statement,
        args: &[String],
        body: &[Statement],
        path: &Path,
        depth: usize,
    ) -> Result<(), SceneError> {
        let instances = instances(s, args)?;
        let saved = self.transform;
        for local in instances {
            // The inner transform first, then the enclosing one.
            self.transform = saved * local;
            self.run(body, path, depth)?;
        }
        self.transform = saved;
        Ok(())
    }

    fn statement(&mut self, s: &Statement) -> Result<(), SceneError> {
        let w = &s.words;
        let arg = |k: usize| w.get(k).map(String::as_str);
        match w[0].as_str() {
            "o" => match arg(1) {
                Some(name) => self.objects.push(name.to_owned()),
                None => {
                    self.objects.pop().ok_or_else(|| s.error("'o' ends an object that was never begun"))?;
                }
            },
            "v" => self.vertex_entity(s)?,
            "p" | "n" => {
                let value = Vec3::new(s.number(1)?, s.number(2)?, s.number(3)?);
                if let Some(v) = self.vertex.as_ref().and_then(|name| self.vertices.get_mut(name)) {
                    if w[0] == "p" { v.point = value } else { v.normal = value }
                }
            }
            "c" => self.colour_entity(s)?,
            "cxy" => {
                let (x, y) = (s.number(1)?, s.number(2)?);
                if !(x >= 0.0 && y > 0.0 && x + y <= 1.0) {
                    return Err(s.error(format!("chromaticity ({x}, {y}) is not a colour")));
                }
                self.material.1.colour = Colour { x, y };
                if let Some(name) = &self.current_colour {
                    self.colours.insert(name.clone(), Colour { x, y });
                }
            }
            "cspec" | "cct" | "cmix" => {
                self.dropped.insert(format!("the hue of colours given as '{}' (read as neutral)", w[0]));
                self.material.1.colour = Colour::NEUTRAL;
            }
            "m" => self.material_entity(s)?,
            "rd" => {
                let rd = s.number(1)?;
                if !(0.0..=1.0).contains(&rd) {
                    return Err(s.error(format!("diffuse reflectance {rd} is outside [0, 1]")));
                }
                let m = &mut self.material.1;
                m.reflectance = m.colour.rgb(rd);
                self.save_material();
            }
            "ed" => {
                let ed = s.number(1)?;
                if ed < 0.0 {
                    return Err(s.error(format!("emittance {ed} is negative")));
                }
                let m = &mut self.material.1;
                m.emission = m.colour.rgb(ed / WHITE_EFFICACY);
                self.save_material();
            }
            "sides" => {
                let sides = s.number(1)?;
                self.material.1.one_sided = sides == 1.0;
                self.save_material();
            }
            "rs" | "ts" | "td" => {
                if s.number(1)? > 0.0 {
                    let what = if w[0] == "rs" { "specular reflection (rs)" } else { "transmission (ts, td)" };
                    self.dropped.insert(what.into());
                }
            }
            "ir" => {}
            "f" => {
                let points: Vec<Vec3> = w[1..].iter().map(|name| self.point(s, name)).collect::<Result<_, _>>()?;
                if points.len() < 3 {
                    return Err(s.error("a face wants at least three vertices"));
                }
                self.face(points);
            }
            "sph" => {
                let (centre, radius) = (self.point(s, arg(1).unwrap_or_default())?, s.number(2)?);
                self.sphere(s, centre, radius)?;
            }
            "cyl" | "cone" => {
                let cone = w[0] == "cone";
                let a = self.point(s, arg(1).unwrap_or_default())?;
                let r1 = s.number(2)?;
                let b = self.point(s, arg(3).unwrap_or_default())?;
                let r2 = if cone { s.number(4)? } else { r1 };
                if (r1 < 0.0) != (r2 < 0.0) && r1 != 0.0 && r2 != 0.0 || r1 == 0.0 && r2 == 0.0 || a == b {
                    return Err(s.error("a cylinder or cone wants distinct ends and radii of one sign, not both zero"));
                }
                self.cone(a, r1, b, r2);
            }
            "ring" => self.ring_statement(s)?,
            "prism" => self.prism_statement(s)?,
            "torus" | "ies" => {
                self.dropped.insert(format!("'{}' entities", w[0]));
            }
            other => {
                // As MGF's own parser lets a reader do: passed over, and told of.
                self.unknown += 1;
                self.first_unknown.get_or_insert_with(|| format!("{}:{}: '{other}'", s.file.display(), s.line));
            }
        }
        Ok(())
    }

    /// `v NAME = [TEMPLATE]` defines a vertex and makes it the one in use; `v NAME` uses one; `v` none.
    fn vertex_entity(&mut self, s: &Statement) -> Result<(), SceneError> {
        if s.words.len() > 2 && s.words[2] != "=" {
            return Err(s.error("expected 'v NAME =' or 'v NAME'"));
        }
        self.vertex = named(s, &mut self.vertices, "vertex", Vertex::default())?.map(|(name, _)| name);
        Ok(())
    }

    /// `c NAME = [TEMPLATE]` defines a colour and makes it the one in use; `c NAME` uses one; `c` neutral.
    fn colour_entity(&mut self, s: &Statement) -> Result<(), SceneError> {
        let (name, colour) = named(s, &mut self.colours, "colour", Colour::NEUTRAL)?.unzip();
        self.material.1.colour = colour.unwrap_or(Colour::NEUTRAL);
        self.current_colour = name;
        Ok(())
    }

    /// `m NAME = [TEMPLATE]` defines a material and makes it the one in use; `m NAME` uses one; `m` the default.
    fn material_entity(&mut self, s: &Statement) -> Result<(), SceneError> {
        self.material = named(s, &mut self.materials, "material", MgfMaterial::default())?.unwrap_or_default();
        Ok(())
    }

    /// `ring CENTRE INNER OUTER`: a flat annulus about the centre vertex's normal.
    fn ring_statement(&mut self, s: &Statement) -> Result<(), SceneError> {
        let w = &s.words;
        let arg = |k: usize| w.get(k).map(String::as_str);
        let name = arg(1).unwrap_or_default();
        let centre = self.point(s, name)?;
        let normal = self.transform.transform_vector3(self.vertices[name].normal).normalize_or_zero();
        let (inner, outer) = (s.number(2)?, s.number(3)?);
        if normal == Vec3::ZERO {
            return Err(s.error(format!("a ring wants a normal on its centre vertex '{name}'")));
        }
        if !(inner >= 0.0 && outer > inner) {
            return Err(s.error(format!("ring radii {inner} and {outer}: want 0 <= inner < outer")));
        }
        self.ring(centre, normal, inner, outer);
        Ok(())
    }

    /// `prism V1 V2 V3 ... LENGTH`: a base polygon extruded along its normal.
    fn prism_statement(&mut self, s: &Statement) -> Result<(), SceneError> {
        let w = &s.words;
        let length = s.number(w.len() - 1)?;
        let mut base: Vec<Vec3> = w[1..w.len() - 1].iter().map(|name| self.point(s, name)).collect::<Result<_, _>>()?;
        // Mirrored, the base's corners run the other way round: put them back, so that
        // its normal is the mirror image of the one it was given with.
        if self.transform.determinant() < 0.0 {
            base.reverse();
        }
        if base.len() < 3 || length == 0.0 {
            return Err(s.error("a prism wants at least three vertices and a length"));
        }
        self.prism(base, length);
        Ok(())
    }

    /// Keeps the material in use as it now stands, under its name.
    fn save_material(&mut self) {
        if !self.material.0.is_empty() {
            self.materials.insert(self.material.0.clone(), self.material.1);
        }
    }

    /// Where vertex `name` is, under the transform in use.
    fn point(&self, s: &Statement, name: &str) -> Result<Vec3, SceneError> {
        let v = self.vertices.get(name).ok_or_else(|| s.error(format!("vertex '{name}' is not defined")))?;
        Ok(self.transform.transform_point3(v.point))
    }

    /// Adds a polygon, counter-clockwise from its front, of the material in use.
    fn face(&mut self, mut points: Vec<Vec3>) {
        // A mirroring transform turns the faces over: keep their fronts.
        if self.transform.determinant() < 0.0 {
            points.reverse();
        }
        let (name, m) = &self.material;
        if !m.one_sided {
            self.two_sided.insert(if name.is_empty() { "unnamed".into() } else { name.clone() });
        }
        let (reflectance, capped) = capped_reflectance(m.reflectance);
        if capped {
            self.dropped.insert(format!("reflectances above {MAX_REFLECTANCE} (read as {MAX_REFLECTANCE})"));
        }
        let material = Material::emitter(reflectance, m.emission);
        let object = if self.objects.is_empty() { self.default_object.clone() } else { self.objects.join(".") };
        let object = self.builder.object(&object);
        self.builder.polygon(object, &points, material);
    }

    /// Two unit vectors at right angles to `axis` and to each other.
    fn frame(axis: Vec3) -> (Vec3, Vec3) {
        let u = axis.any_orthonormal_vector();
        (u, axis.cross(u))
    }

    /// A sphere of `SEGMENTS` x `SEGMENTS / 2` facets, facing out (or in, for a negative
    /// radius), its centre and size under the transform in use.
    fn sphere(&mut self, s: &Statement, centre: Vec3, radius: f32) -> Result<(), SceneError> {
        if radius == 0.0 {
            return Err(s.error("a sphere of radius 0"));
        }
        let scale = self.transform.transform_vector3(Vec3::X).length();
        let r = radius.abs() * scale;
        let bands = SEGMENTS / 2;
        let at = |band: usize, k: usize| {
            let theta = std::f32::consts::PI * band as f32 / bands as f32;
            let phi = std::f32::consts::TAU * k as f32 / SEGMENTS as f32;
            centre + r * Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
        };
        let saved = std::mem::replace(&mut self.transform, Mat4::IDENTITY);
        for band in 0..bands {
            for k in 0..SEGMENTS {
                let mut quad = vec![at(band, k), at(band, k + 1), at(band + 1, k + 1), at(band + 1, k)];
                quad.dedup_by(|a, b| (*a - *b).length() < 1e-7 * r);
                if radius < 0.0 {
                    quad.reverse();
                }
                if quad.len() >= 3 {
                    self.face(quad);
                }
            }
        }
        self.transform = saved;
        Ok(())
    }

    /// An open cone (a cylinder where `r1 == r2`) from `a` to `b`, facing out (both radii not
    /// positive: in), points already transformed.
    fn cone(&mut self, a: Vec3, r1: f32, b: Vec3, r2: f32) {
        let scale = self.transform.transform_vector3(Vec3::X).length();
        let (u, v) = Reader::frame((b - a).normalize());
        let inward = r1 < 0.0 || r2 < 0.0;
        let ring = |c: Vec3, r: f32, k: usize| {
            let phi = std::f32::consts::TAU * k as f32 / SEGMENTS as f32;
            c + r.abs() * scale * (u * phi.cos() + v * phi.sin())
        };
        let saved = std::mem::replace(&mut self.transform, Mat4::IDENTITY);
        for k in 0..SEGMENTS {
            let mut quad = vec![ring(a, r1, k), ring(a, r1, k + 1), ring(b, r2, k + 1), ring(b, r2, k)];
            quad.dedup_by(|p, q| (*p - *q).length() == 0.0);
            if quad.len() > 3 && quad[0] == quad[3] {
                quad.pop();
            }
            if inward {
                quad.reverse();
            }
            self.face(quad);
        }
        self.transform = saved;
    }

    /// A flat ring (a disk where `inner == 0`) facing `normal`, already transformed.
    fn ring(&mut self, centre: Vec3, normal: Vec3, inner: f32, outer: f32) {
        let scale = self.transform.transform_vector3(Vec3::X).length();
        let (u, v) = Reader::frame(normal);
        let at = |r: f32, k: usize| {
            let phi = std::f32::consts::TAU * k as f32 / SEGMENTS as f32;
            centre + r * scale * (u * phi.cos() + v * phi.sin())
        };
        let saved = std::mem::replace(&mut self.transform, Mat4::IDENTITY);
        if inner == 0.0 {
            self.face((0..SEGMENTS).map(|k| at(outer, k)).collect());
        } else {
            for k in 0..SEGMENTS {
                self.face(vec![at(inner, k), at(outer, k), at(outer, k + 1), at(inner, k + 1)]);
            }
        }
        self.transform = saved;
    }

    /// A closed right prism on `base` (transformed), extruded `length` against its normal
    /// (along it, faces inward, for a negative length).
    fn prism(&mut self, base: Vec<Vec3>, length: f32) {
        let (_, normal) = super::mesh::polygon_area_normal(&base);
        let scale = self.transform.transform_vector3(Vec3::X).length();
        let offset = -normal.as_vec3() * length * scale;
        let top: Vec<Vec3> = base.iter().map(|&p| p + offset).collect();
        let saved = std::mem::replace(&mut self.transform, Mat4::IDENTITY);
        let inward = length < 0.0;
        let mut faces = vec![base.clone(), top.iter().rev().copied().collect::<Vec<_>>()];
        for k in 0..base.len() {
            let next = (k + 1) % base.len();
            faces.push(vec![base[next], base[k], top[k], top[next]]);
        }
        for mut face in faces {
            if inward {
                face.reverse();
            }
            self.face(face);
        }
        self.transform = saved;
    }
}

/// An MGF context entity (`v`, `c`, `m`) as its statement names it: `X NAME = [TEMPLATE]`
/// defines `NAME` in `table` (as `TEMPLATE`, or `fresh`) and uses it, `X NAME` uses one defined,
/// and a bare `X` uses none (`None`). `what` names the kind in errors.
fn named<T: Copy>(
    s: &Statement,
    table: &mut HashMap<String, T>,
    what: &str,
    fresh: T,
) -> Result<Option<(String, T)>, SceneError> {
    let arg = |k: usize| s.words.get(k).map(String::as_str);
    let defined = |table: &HashMap<String, T>, name: &str| {
        table.get(name).copied().ok_or_else(|| s.error(format!("{what} '{name}' is not defined")))
    };
    match (arg(1), arg(2)) {
        (Some(name), Some("=")) => {
            let value = arg(3).map_or(Ok(fresh), |template| defined(table, template))?;
            table.insert(name.to_owned(), value);
            Ok(Some((name.to_owned(), value)))
        }
        (Some(name), _) => Ok(Some((name.to_owned(), defined(table, name)?))),
        (None, _) => Ok(None),
    }
}

/// The transforms of `xf` arguments `args`: one, or one per instance of an array. Arguments
/// apply in the order given; `-i N` repeats those after it (up to the next `-i` or `-a`) N
/// times; `-a N` makes N instances, the arguments after it applied 0 to N - 1 times after
/// those before.
fn instances(s: &Statement, args: &[String]) -> Result<Vec<Mat4>, SceneError> {
    let mut instances = vec![Mat4::IDENTITY];
    // The segment since the last `-a` (its instance count, `None` before the first), and
    // within it the group since the last `-i` with its repeat count.
    let (mut segment, mut array): (Mat4, Option<usize>) = (Mat4::IDENTITY, None);
    let (mut group, mut repeat) = (Mat4::IDENTITY, 1usize);
    // The `n` numbers after argument `op`.
    let numbers = |op: usize, n: usize| -> Result<Vec<f32>, SceneError> {
        (1..=n)
            .map(|k| args.get(op + k).and_then(|w| w.parse::<f32>().ok()).filter(|v| v.is_finite()))
            .collect::<Option<Vec<f32>>>()
            .ok_or_else(|| s.error(format!("xf: '{}' wants {n} number(s) after it", args[op])))
    };
    let close_group = |segment: &mut Mat4, group: &mut Mat4, repeat: usize| {
        for _ in 0..repeat {
            *segment = *group * *segment;
        }
        *group = Mat4::IDENTITY;
    };
    let close_segment = |instances: &mut Vec<Mat4>, segment: Mat4, array: Option<usize>| {
        *instances = match array {
            None => instances.iter().map(|&m| segment * m).collect(),
            Some(n) => {
                let mut out = Vec::with_capacity(instances.len() * n);
                let mut power = Mat4::IDENTITY;
                for _ in 0..n {
                    out.extend(instances.iter().map(|&m| power * m));
                    power = segment * power;
                }
                out
            }
        };
    };
    let mut i = 0;
    while i < args.len() {
        let op = match args[i].as_str() {
            "-t" => {
                let t = Vec3::from_slice(&numbers(i, 3)?);
                i += 3;
                Mat4::from_translation(t)
            }
            "-rx" | "-ry" | "-rz" => {
                let angle = numbers(i, 1)?[0].to_radians();
                let m = match args[i].as_str() {
                    "-rx" => Mat4::from_rotation_x(angle),
                    "-ry" => Mat4::from_rotation_y(angle),
                    _ => Mat4::from_rotation_z(angle),
                };
                i += 1;
                m
            }
            "-s" => {
                let f = numbers(i, 1)?[0];
                if f == 0.0 {
                    return Err(s.error("xf: a scale of 0"));
                }
                i += 1;
                Mat4::from_scale(Vec3::splat(f))
            }
            "-mx" => Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
            "-my" => Mat4::from_scale(Vec3::new(1.0, -1.0, 1.0)),
            "-mz" => Mat4::from_scale(Vec3::new(1.0, 1.0, -1.0)),
            "-i" | "-a" => {
                let n = numbers(i, 1)?[0];
                if !(1.0..=1e6).contains(&n) {
                    return Err(s.error(format!("xf: {} {n}: want a count from 1 to a million", args[i])));
                }
                close_group(&mut segment, &mut group, repeat);
                repeat = 1;
                if args[i] == "-i" {
                    repeat = n as usize;
                } else {
                    close_segment(&mut instances, segment, array);
                    segment = Mat4::IDENTITY;
                    array = Some(n as usize);
                    if instances.len() * n as usize > 1 << 20 {
                        return Err(s.error("xf: arrays of more than a million instances"));
                    }
                }
                i += 2;
                continue;
            }
            other => return Err(s.error(format!("xf: '{other}' is not a transform"))),
        };
        group = op * group;
        i += 1;
    }
    close_group(&mut segment, &mut group, repeat);
    close_segment(&mut instances, segment, array);
    Ok(instances)
}
