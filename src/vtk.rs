//! VTK output for ParaView: a frame is one XML unstructured grid (`.vtu`). It holds, as cells of one grid (told
//! apart by the cell array `kind`):
//! - the balls, as vertex cells at their centres (point arrays radius, velocity, spin, force, id and, per joint,
//!   the JSC side mark), shown as spheres by ParaView's Point Gaussian representation scaled by `radius`;
//! - the intact parallel bonds, as lines between the two centres (cell arrays normal force, shear force);
//! - the bond breaks, as vertex cells at the break points (cell arrays mode, 0 tension and 1 shear, and step);
//! - the walls and the joint planes, as polygons (a plane drawn as a square as wide as the balls' extent, a
//!   disk patch as its circumscribed square, a shear-box half as its rectangle).
//!
//! Two dimensions are written in the z = 0 plane. ASCII keeps the writer small and the files readable; a frame
//! of 1e5 balls is about 20 MB.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};
use crate::space::{Space, Vector};
use crate::wall::Patch;
use crate::world::World;

const VERTEX: u8 = 1;
const LINE: u8 = 3;
const POLYGON: u8 = 7;

/// What a cell is, in the cell array `kind`.
#[derive(Clone, Copy)]
enum Kind {
    Ball = 0,
    Bond = 1,
    Break = 2,
    Wall = 3,
    Joint = 4,
}

/// A data array: its name, components per entry, values, and whether VTK should read them as integers.
struct Array {
    name: String,
    components: usize,
    values: Vec<f64>,
    integer: bool,
}

impl Array {
    fn new(name: impl Into<String>, components: usize) -> Self {
        Array {
            name: name.into(),
            components,
            values: vec![],
            integer: false,
        }
    }

    fn integers(name: impl Into<String>) -> Self {
        Array {
            integer: true,
            ..Array::new(name, 1)
        }
    }
}

/// Points, cells (type and point indices) and their arrays, as a `.vtu` file holds them.
#[derive(Default)]
struct Grid {
    points: Vec<[f64; 3]>,
    cells: Vec<(u8, Vec<usize>)>,
    point_data: Vec<Array>,
    cell_data: Vec<Array>,
}

fn xyz<V: Vector>(v: V) -> [f64; 3] {
    std::array::from_fn(|k| if k < V::LEN { v.get(k) } else { 0.0 })
}

/// An angular vector in 3D components: the 2D spin is about z.
fn angular<A: Vector>(a: A) -> [f64; 3] {
    if A::LEN == 1 {
        [0.0, 0.0, a.get(0)]
    } else {
        xyz(a)
    }
}

/// Two unit vectors spanning the plane normal to `n` (only the first in 2D).
fn plane_axes(n: [f64; 3], dim: usize) -> ([f64; 3], [f64; 3]) {
    if dim == 2 {
        return ([-n[1], n[0], 0.0], [0.0; 3]);
    }
    let helper = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let t1 = cross(n, helper);
    let norm = t1.iter().map(|c| c * c).sum::<f64>().sqrt();
    let t1 = t1.map(|c| c / norm);
    (t1, cross(n, t1))
}

impl Grid {
    /// Adds a polygon around `point` normal to `normal`, `half` wide along each in-plane axis (a segment in 2D).
    fn add_plane(&mut self, point: [f64; 3], normal: [f64; 3], half: [f64; 2], dim: usize) {
        let (t1, t2) = plane_axes(normal, dim);
        let at = |a: f64, b: f64| -> [f64; 3] {
            std::array::from_fn(|k| point[k] + a * half[0] * t1[k] + b * half[1] * t2[k])
        };
        let corners: Vec<[f64; 3]> = if dim == 2 {
            vec![at(-1.0, 0.0), at(1.0, 0.0)]
        } else {
            vec![at(-1.0, -1.0), at(1.0, -1.0), at(1.0, 1.0), at(-1.0, 1.0)]
        };
        let first = self.points.len();
        let kind = if dim == 2 { LINE } else { POLYGON };
        self.cells
            .push((kind, (first..first + corners.len()).collect()));
        self.points.extend(corners);
    }
}

/// The frame of `world`, as [`write`] saves it.
fn frame<S: Space>(world: &World<S>) -> Grid {
    let balls = world.balls();
    let mut g = Grid::default();
    let n = balls.len();
    g.points.extend(balls.position.iter().map(|&x| xyz(x)));
    g.cells.extend((0..n).map(|i| (VERTEX, vec![i])));
    let mut kind: Vec<Kind> = vec![Kind::Ball; n];

    let mut normal_force = vec![0.0; n];
    let mut shear_force = vec![0.0; n];
    for (report, state) in world.bonds() {
        let (Ok(a), Ok(b)) = (
            balls.index_of(report.balls.0),
            balls.index_of(report.balls.1),
        ) else {
            continue;
        };
        g.cells.push((LINE, vec![a, b]));
        kind.push(Kind::Bond);
        normal_force.push(state.normal_force);
        shear_force.push(state.shear_force.norm());
    }
    let (mut mode, mut step) = (vec![-1.0; kind.len()], vec![-1.0; kind.len()]);
    for b in world.breaks() {
        g.cells.push((VERTEX, vec![g.points.len()]));
        g.points.push(xyz(b.position));
        kind.push(Kind::Break);
        mode.push(b.mode as u8 as f64);
        step.push(b.step as f64);
    }

    // Unbounded planes are drawn as wide as the balls reach from their centroid.
    let centroid: [f64; 3] =
        std::array::from_fn(|k| g.points[..n].iter().map(|p| p[k]).sum::<f64>() / n.max(1) as f64);
    let reach = g.points[..n]
        .iter()
        .zip(&balls.radius)
        .map(|(p, r)| {
            (0..3)
                .map(|k| (p[k] - centroid[k]).powi(2))
                .sum::<f64>()
                .sqrt()
                + r
        })
        .fold(0.0, f64::max);
    for w in world.walls() {
        let half = match w.patch {
            Patch::Plane => [reach; 2],
            Patch::Disk(e) => [e; 2],
            Patch::Box(h) => {
                let (t1, t2) = plane_axes(xyz(w.normal), S::DIM);
                let h = xyz(h);
                let along = |t: [f64; 3]| (0..3).map(|k| (t[k] * h[k]).abs()).sum::<f64>();
                [along(t1), along(t2)]
            }
        };
        g.add_plane(xyz(w.point), xyz(w.normal), half, S::DIM);
        kind.push(Kind::Wall);
    }
    for j in world.joints() {
        let half = j.extent.unwrap_or(reach);
        g.add_plane(xyz(j.point), xyz(j.normal), [half; 2], S::DIM);
        kind.push(Kind::Joint);
    }
    let cells = kind.len();
    for column in [&mut normal_force, &mut shear_force, &mut mode, &mut step] {
        column.resize(cells, 0.0);
    }

    let points = g.points.len();
    let mut point_array = |name: &str, components: usize, values: Vec<f64>, integer: bool| {
        let mut a = Array::new(name, components);
        a.values = values;
        a.values.resize(points * components, 0.0);
        a.integer = integer;
        g.point_data.push(a);
    };
    point_array("radius", 1, balls.radius.clone(), false);
    point_array(
        "velocity",
        3,
        balls.velocity.iter().flat_map(|&v| xyz(v)).collect(),
        false,
    );
    point_array(
        "spin",
        3,
        balls.spin.iter().flat_map(|&w| angular(w)).collect(),
        false,
    );
    point_array(
        "force",
        3,
        balls.force.iter().flat_map(|&f| xyz(f)).collect(),
        false,
    );
    point_array(
        "id",
        1,
        balls.id.iter().map(|&id| id as f64).collect(),
        true,
    );
    for k in 0..world.joints().len() {
        let marks = world.side_marks(k);
        let side = (0..n)
            .map(|i| f64::from(marks.get(i).copied().unwrap_or(0)))
            .collect();
        point_array(&format!("joint_{k}_side"), 1, side, true);
    }

    let mut kinds = Array::integers("kind");
    kinds.values = kind.iter().map(|&k| k as u8 as f64).collect();
    let mut cell_array = |name: &str, values: Vec<f64>, integer: bool| {
        let mut a = Array::new(name, 1);
        a.values = values;
        a.integer = integer;
        g.cell_data.push(a);
    };
    cell_array("bond_normal_force", normal_force, false);
    cell_array("bond_shear_force", shear_force, false);
    cell_array("break_mode", mode, true);
    cell_array("break_step", step, true);
    g.cell_data.push(kinds);
    g
}

fn write_array(out: &mut String, a: &Array) {
    let kind = if a.integer { "Int64" } else { "Float64" };
    let _ = writeln!(
        out,
        "<DataArray type=\"{kind}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"ascii\">",
        a.name, a.components
    );
    for v in &a.values {
        if a.integer {
            let _ = write!(out, "{} ", *v as i64);
        } else {
            let _ = write!(out, "{v:e} ");
        }
    }
    out.push_str("\n</DataArray>\n");
}

fn grid_text(g: &Grid) -> String {
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n<UnstructuredGrid>\n",
    );
    let _ = writeln!(
        out,
        "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">",
        g.points.len(),
        g.cells.len()
    );
    out.push_str("<PointData>\n");
    g.point_data.iter().for_each(|a| write_array(&mut out, a));
    out.push_str("</PointData>\n<CellData>\n");
    g.cell_data.iter().for_each(|a| write_array(&mut out, a));
    out.push_str("</CellData>\n<Points>\n");
    let mut points = Array::new("points", 3);
    points.values = g.points.iter().flatten().copied().collect();
    write_array(&mut out, &points);
    out.push_str("</Points>\n<Cells>\n");
    let mut connectivity = Array::integers("connectivity");
    let mut offsets = Array::integers("offsets");
    let mut types = Array::integers("types");
    for (kind, points) in &g.cells {
        connectivity.values.extend(points.iter().map(|&p| p as f64));
        offsets.values.push(connectivity.values.len() as f64);
        types.values.push(f64::from(*kind));
    }
    [connectivity, offsets, types]
        .iter()
        .for_each(|a| write_array(&mut out, a));
    out.push_str("</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    out
}

fn save(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text)
        .map_err(|e| Error::invalid("path", format!("cannot write {}: {e}", path.display())))
}

/// Writes `world` as one frame (`.vtu`) at `path`.
pub fn write<S: Space>(world: &World<S>, path: &Path) -> Result<()> {
    save(path, &grid_text(&frame(world)))
}

/// A running world as a test's progress callback sees it: enough to save a frame of it, whatever its
/// dimension.
pub trait Frame {
    fn write_vtk(&self, path: &Path) -> Result<()>;
    /// Simulated time [s], the frame's place in a series.
    fn time(&self) -> f64;
}

impl<S: Space> Frame for World<S> {
    fn write_vtk(&self, path: &Path) -> Result<()> {
        write(self, path)
    }

    fn time(&self) -> f64 {
        World::time(self)
    }
}

/// Writes a ParaView series (`.pvd`) of `frames`: each frame's simulated time and its file, named relative to
/// the series' directory.
pub fn write_series(path: &Path, frames: &[(f64, String)]) -> Result<()> {
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" \
         byte_order=\"LittleEndian\">\n<Collection>\n",
    );
    for (time, file) in frames {
        out.push_str(&format!(
            "<DataSet timestep=\"{time:e}\" part=\"0\" file=\"{}\"/>\n",
            escape(file)
        ));
    }
    out.push_str("</Collection>\n</VTKFile>\n");
    save(path, &out)
}

/// `text` with the characters XML reserves in an attribute escaped.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
