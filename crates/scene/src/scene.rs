//! The room: furniture, movable objects, zones, way points, and how the motion-capture
//! frame sits in it. Read from RON (`fixtures/scenes/lab.ron`) into a plain [`SceneSpec`],
//! then checked once into a [`Scene`].

use crate::error::SceneError;
use crate::geometry::{Circle, Footprint, Point, Point3};
use crate::grid::Grid;
use crate::vocab::{Location, Object, ObjectKind, Zone};
use serde::{Deserialize, Serialize};

/// What a piece of furniture is. Tables and shelves are surfaces objects rest on; chairs
/// are obstacles only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum FurnitureKind {
    /// The table (exactly one).
    Table,
    /// A chair (any number; the lab has two identical ones).
    Chair,
    /// The small shelf (exactly one).
    SmallShelf,
    /// The big shelf (exactly one).
    BigShelf,
}

impl FurnitureKind {
    /// The location of objects resting on it, for surfaces.
    pub fn location(self) -> Option<Location> {
        match self {
            FurnitureKind::Table => Some(Location::Table),
            FurnitureKind::SmallShelf => Some(Location::SmallShelf),
            FurnitureKind::BigShelf => Some(Location::BigShelf),
            FurnitureKind::Chair => None,
        }
    }
}

/// The room of a scene file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RoomSpec {
    /// Extent along `x`, metres.
    pub width: f64,
    /// Extent along `y`, metres.
    pub depth: f64,
    /// Thickness of the walls, inside the room's extent, metres.
    pub wall_thickness: f64,
}

/// The grid of a scene file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Side of a cell, metres; must divide the room's width and depth.
    pub cell_size: f64,
}

/// A piece of furniture in a scene file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FurnitureSpec {
    /// A unique name.
    pub name: String,
    /// What it is.
    pub kind: FurnitureKind,
    /// Centre of the footprint, metres.
    pub center: (f64, f64),
    /// Width and depth of the footprint (along its own axes), metres.
    pub size: (f64, f64),
    /// Counter-clockwise rotation of the footprint, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Height of the top, metres.
    pub height: f64,
    /// Heights of the levels objects rest on (surfaces only), metres.
    #[serde(default)]
    pub levels: Vec<f64>,
    /// Kinds of objects that fit on it (surfaces only; all when absent).
    #[serde(default)]
    pub accepts: Option<Vec<ObjectKind>>,
    /// Name of its rigid body in recordings, if it is tracked.
    #[serde(default)]
    pub body: Option<String>,
}

/// A movable object in a scene file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Which object.
    pub object: Object,
    /// Name of its rigid body in recordings (its pivot at the centre of its base).
    pub body: String,
    /// Radius of its footprint, metres.
    pub radius: f64,
    /// Height, metres.
    pub height: f64,
}

/// A zone circle in a scene file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneSpec {
    /// The zone (`Table`, `BigShelf` or `SmallShelf`; `Away` is the rest of the room).
    pub zone: Zone,
    /// Centre, metres.
    pub center: (f64, f64),
    /// Radius, metres.
    pub radius: f64,
}

/// A way point in a scene file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WayPointSpec {
    /// The zone it serves.
    pub zone: Zone,
    /// Position, metres.
    pub at: (f64, f64),
}

/// How the person appears in recordings.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PersonSpec {
    /// Names of rigid bodies that track the person (a hip or head body), in order of
    /// preference.
    pub bodies: Vec<String>,
    /// Name of the skeleton bone that tracks the person (a Motive bone is named
    /// `SKELETON_BONE` or `SKELETON:BONE`), used when none of the rigid bodies is present.
    #[serde(default)]
    pub bone: Option<String>,
    /// Radius of the body around the tracked point, metres (for clearance).
    pub radius: f64,
}

/// Where the motion-capture frame sits in the scene.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CaptureSpec {
    /// Scene coordinates of the capture frame's origin, metres.
    pub origin: (f64, f64),
    /// Counter-clockwise rotation of the capture frame's floor axes in the scene, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
}

/// A scene file as written (see `docs/formats.md`); [`Scene::try_from`] checks it.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    /// Name.
    pub name: String,
    /// The room.
    pub room: RoomSpec,
    /// The grid.
    pub grid: GridSpec,
    /// Furniture.
    pub furniture: Vec<FurnitureSpec>,
    /// The ten movable objects.
    pub objects: Vec<ObjectSpec>,
    /// The three zone circles.
    pub zones: Vec<ZoneSpec>,
    /// Hysteresis of the zones: one enters a zone at its radius and leaves it beyond the
    /// radius plus this, metres.
    pub zone_hysteresis: f64,
    /// The four way points, one per zone.
    pub way_points: Vec<WayPointSpec>,
    /// The person.
    pub person: PersonSpec,
    /// The motion-capture frame.
    pub capture: CaptureSpec,
}

/// A checked piece of furniture.
#[derive(Debug, Clone, PartialEq)]
pub struct Furniture {
    name: String,
    kind: FurnitureKind,
    footprint: Footprint,
    height: f64,
    levels: Vec<f64>,
    accepts: Vec<ObjectKind>,
    body: Option<String>,
}

impl Furniture {
    /// Its name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// What it is.
    pub fn kind(&self) -> FurnitureKind {
        self.kind
    }
    /// Its footprint.
    pub fn footprint(&self) -> &Footprint {
        &self.footprint
    }
    /// Height of the top, metres.
    pub fn height(&self) -> f64 {
        self.height
    }
    /// Heights objects rest at (empty for chairs).
    pub fn levels(&self) -> &[f64] {
        &self.levels
    }
    /// Kinds of objects that fit on it (empty for chairs).
    pub fn accepts(&self) -> &[ObjectKind] {
        &self.accepts
    }
    /// Its rigid body name in recordings, if tracked.
    pub fn body(&self) -> Option<&str> {
        self.body.as_deref()
    }
    /// The location of objects on it (`None` for chairs).
    pub fn location(&self) -> Option<Location> {
        self.kind.location()
    }
}

/// A checked movable object.
#[derive(Debug, Clone, PartialEq)]
pub struct MovableObject {
    object: Object,
    body: String,
    radius: f64,
    height: f64,
}

impl MovableObject {
    /// Which object.
    pub fn object(&self) -> Object {
        self.object
    }
    /// Its rigid body name in recordings.
    pub fn body(&self) -> &str {
        &self.body
    }
    /// Footprint radius, metres.
    pub fn radius(&self) -> f64 {
        self.radius
    }
    /// Height, metres.
    pub fn height(&self) -> f64 {
        self.height
    }
}

/// Where the capture frame sits in the scene, and which of its axes is up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capture {
    origin: Point,
    yaw: f64,
}

/// The vertical axis of a motion-capture frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum UpAxis {
    /// Y up (OptiTrack Motive): the floor is the X–Z plane, and a right-handed floor frame
    /// with the height towards the viewer is `(X, −Z)`.
    Y,
    /// Z up (the usual C3D convention): the floor is the X–Y plane.
    Z,
}

impl Capture {
    /// The scene point of a capture-frame position (metres) with `up` as the vertical axis.
    ///
    /// Y up: floor `(X, −Z)`, height `Y`. Z up: floor `(X, Y)`, height `Z`. Both are proper
    /// rotations (no mirror image). The floor coordinates are then rotated by the capture
    /// frame's yaw and shifted by its origin.
    pub fn to_scene(&self, v: [f64; 3], up: UpAxis) -> Point3 {
        let (fx, fy, h) = match up {
            UpAxis::Y => (v[0], -v[2], v[1]),
            UpAxis::Z => (v[0], v[1], v[2]),
        };
        let (s, c) = self.yaw.sin_cos();
        Point3::new(self.origin.x + c * fx - s * fy, self.origin.y + s * fx + c * fy, h)
    }

    /// The capture-frame position (metres) of a scene point: the inverse of
    /// [`Capture::to_scene`].
    pub fn from_scene(&self, p: Point3, up: UpAxis) -> [f64; 3] {
        let (s, c) = self.yaw.sin_cos();
        let dx = p.x - self.origin.x;
        let dy = p.y - self.origin.y;
        let fx = c * dx + s * dy;
        let fy = -s * dx + c * dy;
        match up {
            UpAxis::Y => [fx, p.z, -fy],
            UpAxis::Z => [fx, fy, p.z],
        }
    }

    /// The yaw of the capture frame in the scene, radians.
    pub fn yaw(&self) -> f64 {
        self.yaw
    }
}

/// The table-setting world of thesis §4.1: a room with a table, chairs and two shelves, ten
/// movable objects, three zone circles (the rest of the room is away), one way point per
/// zone, and the placement of the motion-capture frame.
///
/// ```
/// use hirl_scene::{Location, Scene, Zone, geometry::Point};
///
/// let scene = Scene::lab();
/// assert_eq!(scene.grid().n_cells(), 10_000);
/// assert_eq!(scene.zone_at(scene.way_point(Zone::BigShelf)), Zone::BigShelf);
/// assert_eq!(scene.zone_at(Point::new(2.0, 0.3)), Zone::Away);
/// assert_eq!(scene.surface(Location::Table).height(), 0.75);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    name: String,
    width: f64,
    depth: f64,
    wall: f64,
    grid: Grid,
    furniture: Vec<Furniture>,
    objects: Vec<MovableObject>,
    zones: [Circle; 3],
    hysteresis: f64,
    way_points: [Point; 4],
    person: PersonSpec,
    capture: Capture,
}

const LAB: &str = include_str!("../../../fixtures/scenes/lab.ron");

impl Scene {
    /// The lab of the thesis, `fixtures/scenes/lab.ron` (compiled in).
    ///
    /// # Panics
    /// If the compiled-in file is invalid, which a test rules out.
    pub fn lab() -> Scene {
        match Scene::from_ron(LAB) {
            Ok(s) => s,
            Err(e) => panic!("fixtures/scenes/lab.ron is invalid: {e}"),
        }
    }

    /// The text of the built-in lab scene.
    pub fn lab_ron() -> &'static str {
        LAB
    }

    /// Parses and checks a scene file.
    ///
    /// # Errors
    /// [`SceneError::Ron`] with line and column for a syntax error or an unknown field, and
    /// the errors of [`Scene::try_from`].
    pub fn from_ron(text: &str) -> Result<Scene, SceneError> {
        let spec: SceneSpec = ron::from_str(text).map_err(|e| SceneError::Ron {
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })?;
        Scene::try_from(spec)
    }

    /// The scene's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Width (along `x`) and depth (along `y`) of the room, metres.
    pub fn size(&self) -> (f64, f64) {
        (self.width, self.depth)
    }
    /// Wall thickness, metres.
    pub fn wall_thickness(&self) -> f64 {
        self.wall
    }
    /// The navigation grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }
    /// All furniture, in file order.
    pub fn furniture(&self) -> &[Furniture] {
        &self.furniture
    }
    /// The furniture an object at `location` rests on.
    ///
    /// # Panics
    /// For [`Location::Person`], which is not a surface.
    pub fn surface(&self, location: Location) -> &Furniture {
        match self.furniture.iter().find(|f| f.location() == Some(location)) {
            Some(f) => f,
            None => panic!("{location} is not a surface of the scene"),
        }
    }
    /// The ten movable objects, in world-state order.
    pub fn objects(&self) -> &[MovableObject] {
        &self.objects
    }
    /// One movable object.
    pub fn object(&self, object: Object) -> &MovableObject {
        &self.objects[object.index()]
    }
    /// The circle of a zone (`None` for away).
    pub fn zone_circle(&self, zone: Zone) -> Option<Circle> {
        (zone != Zone::Away).then(|| self.zones[zone.index()])
    }
    /// The zone hysteresis, metres.
    pub fn zone_hysteresis(&self) -> f64 {
        self.hysteresis
    }
    /// The zone whose circle contains `p` (without hysteresis), or away.
    pub fn zone_at(&self, p: Point) -> Zone {
        Zone::ALL[..3]
            .iter()
            .copied()
            .find(|z| self.zones[z.index()].contains(p))
            .unwrap_or(Zone::Away)
    }
    /// The way point of a zone (thesis §4.3.4: navigation plans between these).
    pub fn way_point(&self, zone: Zone) -> Point {
        self.way_points[zone.index()]
    }
    /// How the person appears in recordings.
    pub fn person(&self) -> &PersonSpec {
        &self.person
    }
    /// The motion-capture frame.
    pub fn capture(&self) -> &Capture {
        &self.capture
    }

    /// The walkable part of the floor: inside the walls.
    pub fn inside_walls(&self, p: Point, margin: f64) -> bool {
        p.x >= self.wall + margin
            && p.y >= self.wall + margin
            && p.x <= self.width - self.wall - margin
            && p.y <= self.depth - self.wall - margin
    }

    /// The surface an object resting at `p` (its base) is on: inside a surface's footprint
    /// grown by `margin` and within `tolerance` of one of its levels.
    pub fn surface_at(&self, p: Point3, margin: f64, tolerance: f64) -> Option<Location> {
        self.furniture.iter().find_map(|f| {
            let loc = f.location()?;
            (f.footprint.inflate(margin).contains(p.plane()) && f.levels.iter().any(|l| (p.z - l).abs() <= tolerance))
                .then_some(loc)
        })
    }

    /// The name of every rigid body a recording of this scene may contain: objects,
    /// tracked furniture and the person's bodies.
    pub fn known_bodies(&self) -> Vec<&str> {
        let mut v: Vec<&str> = self.objects.iter().map(|o| o.body.as_str()).collect();
        v.extend(self.furniture.iter().filter_map(|f| f.body.as_deref()));
        v.extend(self.person.bodies.iter().map(String::as_str));
        v
    }
}

fn finite_positive(field: String, value: f64) -> Result<f64, SceneError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(SceneError::SceneValue {
            field,
            value,
            reason: "must be positive and finite",
        })
    }
}

fn finite(field: String, value: f64) -> Result<f64, SceneError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SceneError::SceneValue {
            field,
            value,
            reason: "must be finite",
        })
    }
}

impl TryFrom<SceneSpec> for Scene {
    type Error = SceneError;

    /// Checks a scene file: positive finite sizes; a grid whose cell divides the room into
    /// at most [`Grid::MAX_CELLS`] cells; furniture inside the room, exactly one table,
    /// small shelf and big shelf, each with levels inside its height; each of the ten
    /// objects exactly once; unique rigid-body names; the three zone circles, separated by
    /// more than twice the hysteresis; one way point per zone, inside its zone (the away
    /// way point outside every circle grown by the hysteresis) and outside all furniture.
    fn try_from(spec: SceneSpec) -> Result<Scene, SceneError> {
        let width = finite_positive("room.width".into(), spec.room.width)?;
        let depth = finite_positive("room.depth".into(), spec.room.depth)?;
        let wall = finite("room.wall_thickness".into(), spec.room.wall_thickness)?;
        if wall < 0.0 || 2.0 * wall >= width.min(depth) {
            return Err(SceneError::SceneValue {
                field: "room.wall_thickness".into(),
                value: wall,
                reason: "must be at least 0 and leave room inside the walls",
            });
        }
        let cell = finite_positive("grid.cell_size".into(), spec.grid.cell_size)?;
        let nx = (width / cell).round();
        let ny = (depth / cell).round();
        if (nx * cell - width).abs() > 1e-9 || (ny * cell - depth).abs() > 1e-9 {
            return Err(SceneError::SceneValue {
                field: "grid.cell_size".into(),
                value: cell,
                reason: "must divide the room's width and depth",
            });
        }
        let grid = Grid::new(nx as usize, ny as usize, cell)?;

        let mut furniture = Vec::with_capacity(spec.furniture.len());
        for (i, f) in spec.furniture.iter().enumerate() {
            let at = |field: &str| format!("furniture[{i}] ({}).{field}", f.name);
            let center = Point::new(finite(at("center"), f.center.0)?, finite(at("center"), f.center.1)?);
            let w = finite_positive(at("size"), f.size.0)?;
            let d = finite_positive(at("size"), f.size.1)?;
            let yaw = finite(at("yaw_deg"), f.yaw_deg)?.to_radians();
            let height = finite_positive(at("height"), f.height)?;
            let footprint = Footprint::new(center, w, d, yaw);
            for c in footprint.corners() {
                if c.x < -1e-9 || c.y < -1e-9 || c.x > width + 1e-9 || c.y > depth + 1e-9 {
                    return Err(SceneError::SceneValue {
                        field: at("center"),
                        value: c.x.min(c.y),
                        reason: "puts the footprint outside the room",
                    });
                }
            }
            let is_surface = f.kind.location().is_some();
            if is_surface && f.levels.is_empty() {
                return Err(SceneError::SceneMissing {
                    what: format!("levels of {} (a surface needs at least one)", f.name),
                });
            }
            if !is_surface && (!f.levels.is_empty() || f.accepts.is_some()) {
                return Err(SceneError::SceneValue {
                    field: at("levels"),
                    value: f.levels.len() as f64,
                    reason: "a chair is not a surface: it has no levels and accepts nothing",
                });
            }
            for &l in &f.levels {
                if !(l.is_finite() && l > 0.0 && l <= height + 1e-9) {
                    return Err(SceneError::SceneValue {
                        field: at("levels"),
                        value: l,
                        reason: "a level must lie between the floor and the top",
                    });
                }
            }
            let accepts = match (&f.accepts, is_surface) {
                (_, false) => Vec::new(),
                (None, true) => ObjectKind::ALL.to_vec(),
                (Some(a), true) => {
                    let mut a = a.clone();
                    a.sort();
                    a.dedup();
                    a
                }
            };
            if furniture.iter().any(|g: &Furniture| g.name == f.name) {
                return Err(SceneError::SceneDuplicate {
                    what: format!("furniture name {:?}", f.name),
                });
            }
            furniture.push(Furniture {
                name: f.name.clone(),
                kind: f.kind,
                footprint,
                height,
                levels: f.levels.clone(),
                accepts,
                body: f.body.clone(),
            });
        }
        for kind in [FurnitureKind::Table, FurnitureKind::SmallShelf, FurnitureKind::BigShelf] {
            let n = furniture.iter().filter(|f| f.kind == kind).count();
            if n != 1 {
                return Err(SceneError::SceneMissing {
                    what: format!("exactly one {kind:?} (found {n})"),
                });
            }
        }

        let mut objects: Vec<Option<MovableObject>> = vec![None; 10];
        for (i, o) in spec.objects.iter().enumerate() {
            let at = |field: &str| format!("objects[{i}] ({}).{field}", o.object);
            let slot = &mut objects[o.object.index()];
            if slot.is_some() {
                return Err(SceneError::SceneDuplicate {
                    what: format!("object {}", o.object),
                });
            }
            *slot = Some(MovableObject {
                object: o.object,
                body: o.body.clone(),
                radius: finite_positive(at("radius"), o.radius)?,
                height: finite_positive(at("height"), o.height)?,
            });
        }
        let objects: Vec<MovableObject> = objects
            .into_iter()
            .enumerate()
            .map(|(i, o)| {
                o.ok_or_else(|| SceneError::SceneMissing {
                    what: format!("object {}", Object::ALL[i]),
                })
            })
            .collect::<Result<_, _>>()?;

        let hysteresis = finite("zone_hysteresis".into(), spec.zone_hysteresis)?;
        if hysteresis < 0.0 {
            return Err(SceneError::SceneValue {
                field: "zone_hysteresis".into(),
                value: hysteresis,
                reason: "must not be negative",
            });
        }
        let mut zones: [Option<Circle>; 3] = [None; 3];
        for (i, z) in spec.zones.iter().enumerate() {
            let at = |field: &str| format!("zones[{i}] ({:?}).{field}", z.zone);
            if z.zone == Zone::Away {
                return Err(SceneError::SceneValue {
                    field: at("zone"),
                    value: 3.0,
                    reason: "away is the rest of the room and has no circle",
                });
            }
            let circle = Circle {
                center: Point::new(finite(at("center"), z.center.0)?, finite(at("center"), z.center.1)?),
                radius: finite_positive(at("radius"), z.radius)?,
            };
            if zones[z.zone.index()].replace(circle).is_some() {
                return Err(SceneError::SceneDuplicate {
                    what: format!("zone {:?}", z.zone),
                });
            }
        }
        let zones = match zones {
            [Some(a), Some(b), Some(c)] => [a, b, c],
            _ => {
                return Err(SceneError::SceneMissing {
                    what: "a circle for each of the zones Table, BigShelf and SmallShelf".into(),
                });
            }
        };
        for a in 0..3 {
            for b in a + 1..3 {
                let distance = zones[a].center.distance(zones[b].center);
                let needed = zones[a].radius + zones[b].radius + 2.0 * hysteresis;
                if distance <= needed {
                    return Err(SceneError::ZonesOverlap {
                        a: Zone::ALL[a],
                        b: Zone::ALL[b],
                        distance,
                        needed,
                    });
                }
            }
        }

        let mut way_points: [Option<Point>; 4] = [None; 4];
        for (i, w) in spec.way_points.iter().enumerate() {
            let at = format!("way_points[{i}] ({:?}).at", w.zone);
            let p = Point::new(finite(at.clone(), w.at.0)?, finite(at, w.at.1)?);
            if way_points[w.zone.index()].replace(p).is_some() {
                return Err(SceneError::SceneDuplicate {
                    what: format!("way point of zone {:?}", w.zone),
                });
            }
        }
        let mut wps = [Point::default(); 4];
        for z in Zone::ALL {
            let p = way_points[z.index()].ok_or_else(|| SceneError::SceneMissing {
                what: format!("way point of zone {z:?}"),
            })?;
            let inside = match z {
                Zone::Away => zones.iter().all(|c| c.center.distance(p) > c.radius + hysteresis),
                z => zones[z.index()].contains(p),
            };
            if !inside {
                return Err(SceneError::WayPointOutsideZone {
                    zone: z,
                    x: p.x,
                    y: p.y,
                });
            }
            if let Some(f) = furniture.iter().find(|f| f.footprint.contains(p)) {
                return Err(SceneError::WayPointBlocked {
                    zone: z,
                    furniture: f.name.clone(),
                });
            }
            if !(p.x > wall && p.y > wall && p.x < width - wall && p.y < depth - wall) {
                return Err(SceneError::WayPointOutsideZone {
                    zone: z,
                    x: p.x,
                    y: p.y,
                });
            }
            wps[z.index()] = p;
        }

        if spec.person.bodies.is_empty() && spec.person.bone.is_none() {
            return Err(SceneError::SceneMissing {
                what: "a rigid body or a bone that tracks the person".into(),
            });
        }
        let person_radius = finite_positive("person.radius".into(), spec.person.radius)?;
        let mut names: Vec<&str> = objects.iter().map(|o| o.body.as_str()).collect();
        names.extend(furniture.iter().filter_map(|f| f.body.as_deref()));
        names.extend(spec.person.bodies.iter().map(String::as_str));
        let mut sorted = names.clone();
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            return Err(SceneError::SceneDuplicate {
                what: format!("rigid body name {:?}", w[0]),
            });
        }
        if let Some(empty) = names.iter().find(|n| n.trim().is_empty()) {
            return Err(SceneError::SceneMissing {
                what: format!("a rigid body name (found {empty:?})"),
            });
        }
        let capture = Capture {
            origin: Point::new(
                finite("capture.origin".into(), spec.capture.origin.0)?,
                finite("capture.origin".into(), spec.capture.origin.1)?,
            ),
            yaw: finite("capture.yaw_deg".into(), spec.capture.yaw_deg)?.to_radians(),
        };
        Ok(Scene {
            name: spec.name,
            width,
            depth,
            wall,
            grid,
            furniture,
            objects,
            zones,
            hysteresis,
            way_points: wps,
            person: PersonSpec {
                radius: person_radius,
                ..spec.person
            },
            capture,
        })
    }
}

/// The person's zone along a path, with hysteresis: one enters a zone where its circle
/// begins and leaves it only beyond the circle grown by the scene's hysteresis, so that
/// noise at a boundary does not flicker between zones.
///
/// ```
/// use hirl_scene::{Scene, Zone, ZoneTracker};
///
/// let scene = Scene::lab();
/// let c = scene.zone_circle(Zone::Table).unwrap();
/// let mut t = ZoneTracker::new(&scene, c.center);
/// assert_eq!(t.zone(), Zone::Table);
/// let edge = |d: f64| hirl_scene::geometry::Point::new(c.center.x, c.center.y + c.radius + d);
/// assert_eq!(t.update(edge(0.01)), None); // inside the hysteresis band: still at the table
/// assert_eq!(t.update(edge(0.06)), Some((Zone::Table, Zone::Away)));
/// assert_eq!(t.update(edge(0.01)), None); // outside the circle: still away
/// assert_eq!(t.update(edge(-0.01)), Some((Zone::Away, Zone::Table)));
/// ```
#[derive(Debug, Clone)]
pub struct ZoneTracker<'a> {
    scene: &'a Scene,
    zone: Zone,
}

impl<'a> ZoneTracker<'a> {
    /// A tracker starting at `start` (in the zone whose circle contains it, else away).
    pub fn new(scene: &'a Scene, start: Point) -> ZoneTracker<'a> {
        ZoneTracker {
            scene,
            zone: scene.zone_at(start),
        }
    }

    /// The current zone.
    pub fn zone(&self) -> Zone {
        self.zone
    }

    /// Moves to `p`; returns `(from, to)` when the zone changes.
    pub fn update(&mut self, p: Point) -> Option<(Zone, Zone)> {
        let from = self.zone;
        if let Some(c) = self.scene.zone_circle(self.zone)
            && c.center.distance(p) > c.radius + self.scene.hysteresis
        {
            self.zone = Zone::Away;
        }
        if self.zone == Zone::Away {
            self.zone = self.scene.zone_at(p);
        }
        (self.zone != from).then_some((from, self.zone))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vocab::Color;

    fn lab_spec() -> SceneSpec {
        ron::from_str(Scene::lab_ron()).unwrap()
    }

    #[test]
    fn the_lab_is_valid_and_as_documented() {
        let s = Scene::lab();
        assert_eq!(s.size(), (4.0, 4.0));
        assert_eq!((s.grid().nx(), s.grid().ny()), (100, 100));
        assert!((s.grid().cell_size() - 0.04).abs() < 1e-12);
        assert_eq!(s.furniture().len(), 5);
        assert_eq!(
            s.furniture()
                .iter()
                .filter(|f| f.kind() == FurnitureKind::Chair)
                .count(),
            2
        );
        for z in Zone::ALL {
            assert_eq!(s.zone_at(s.way_point(z)), z);
        }
        assert!(!s.surface(Location::SmallShelf).accepts().contains(&ObjectKind::Plate));
        assert_eq!(s.known_bodies().len(), 10 + 5 + 2);
    }

    #[test]
    fn capture_frames_map_to_the_floor_and_back() {
        let s = Scene::lab();
        let c = s.capture();
        // Motive: X right, Y up, Z towards the viewer of the front view
        let p = c.to_scene([1.0, 0.9, 0.5], UpAxis::Y);
        assert!((p.x - 3.0).abs() < 1e-12 && (p.y - 1.5).abs() < 1e-12 && (p.z - 0.9).abs() < 1e-12);
        let q = c.to_scene([1.0, 0.5, 0.9], UpAxis::Z);
        assert!((q.x - 3.0).abs() < 1e-12 && (q.y - 2.5).abs() < 1e-12 && (q.z - 0.9).abs() < 1e-12);
        for up in [UpAxis::Y, UpAxis::Z] {
            let v = c.from_scene(Point3::new(0.3, 3.1, 1.2), up);
            let back = c.to_scene(v, up);
            assert!(back.distance(Point3::new(0.3, 3.1, 1.2)) < 1e-12);
        }
        let rotated = Capture {
            origin: Point::new(1.0, 1.0),
            yaw: std::f64::consts::FRAC_PI_2,
        };
        let r = rotated.to_scene([1.0, 0.0, 0.0], UpAxis::Z);
        assert!((r.x - 1.0).abs() < 1e-12 && (r.y - 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_lab_furniture_and_objects_are_those_of_the_file() {
        let s = Scene::lab();
        let names: Vec<&str> = s.furniture().iter().map(Furniture::name).collect();
        assert_eq!(names, ["table", "chair_1", "chair_2", "big_shelf", "small_shelf"]);
        assert_eq!(
            s.surface(Location::SmallShelf).accepts(),
            [ObjectKind::Cup, ObjectKind::JugBowl]
        );
        for l in [Location::Table, Location::BigShelf] {
            assert_eq!(s.surface(l).accepts(), ObjectKind::ALL, "{l}");
        }
        assert!(s.furniture()[1].accepts().is_empty());
        // (radius, height) of a cup, a plate, the jug and the bowl
        for (o, size) in [
            (Object::Cup(Color::Red), (0.04, 0.10)),
            (Object::Plate(Color::Green), (0.13, 0.02)),
            (Object::Jug, (0.07, 0.22)),
            (Object::Bowl, (0.09, 0.08)),
        ] {
            let m = s.object(o);
            assert_eq!((m.object(), (m.radius(), m.height())), (o, size));
        }
    }

    /// The lab's walls are 0.08 m thick: with a margin of 0.1 m a point must lie within
    /// [0.18, 3.82] on both axes, bounds included.
    #[test]
    fn inside_the_walls_means_the_margin_clear_of_every_wall() {
        let s = Scene::lab();
        assert_eq!((s.name(), s.wall_thickness(), s.zone_hysteresis()), ("lab", 0.08, 0.05));
        assert_eq!(s.capture().yaw(), 0.0);
        let inside = |x: f64, y: f64| s.inside_walls(Point::new(x, y), 0.1);
        assert!(inside(2.0, 2.0));
        // the bounds themselves, a hair outside each, on one axis at a time
        let (low, high) = (0.08 + 0.1, 4.0 - 0.08 - 0.1);
        for (x, y) in [(low, 2.0), (high, 2.0), (2.0, low), (2.0, high), (low, high)] {
            assert!(inside(x, y), "({x}, {y})");
        }
        for (x, y) in [
            (low - 1e-9, 2.0),
            (high + 1e-9, 2.0),
            (2.0, low - 1e-9),
            (2.0, high + 1e-9),
            (0.0, 2.0),
            (4.0, 2.0),
            (2.0, -3.0),
        ] {
            assert!(!inside(x, y), "({x}, {y})");
        }
        // with no margin the wall's face is the bound
        assert!(s.inside_walls(Point::new(0.08, 3.92), 0.0));
        assert!(!s.inside_walls(Point::new(0.079, 3.92), 0.0));
    }

    /// A capture frame turned by 30°: its axes point 30° anticlockwise of the scene's.
    #[test]
    fn a_turned_capture_frame_turns_both_floor_axes() {
        let s = build(&|s| s.capture.yaw_deg = 30.0).unwrap();
        let c = s.capture();
        assert!((c.yaw() - 30f64.to_radians()).abs() < 1e-15);
        let (sin, cos) = (0.5, 0.75f64.sqrt());
        // Z up: capture X and Y; Y up: capture X and −Z
        for (v, up, expected) in [
            ([1.0, 0.0, 0.7], UpAxis::Z, (cos, sin)),
            ([0.0, 1.0, 0.7], UpAxis::Z, (-sin, cos)),
            ([1.0, 0.7, 0.0], UpAxis::Y, (cos, sin)),
            ([0.0, 0.7, -1.0], UpAxis::Y, (-sin, cos)),
            (
                [2.0, 0.7, -3.0],
                UpAxis::Y,
                (2.0 * cos - 3.0 * sin, 2.0 * sin + 3.0 * cos),
            ),
        ] {
            let p = c.to_scene(v, up);
            let (x, y) = (p.x - 2.0, p.y - 2.0);
            assert!(
                (x - expected.0).abs() < 1e-12 && (y - expected.1).abs() < 1e-12 && (p.z - 0.7).abs() < 1e-15,
                "{v:?} {up:?}: {p:?}"
            );
            let back = c.from_scene(p, up);
            assert!((0..3).all(|a| (back[a] - v[a]).abs() < 1e-12), "{v:?} {up:?}: {back:?}");
        }
    }

    #[test]
    fn bad_scenes_are_rejected_naming_the_field() {
        let check = refused;
        check(&|s| s.room.width = -1.0, "room.width");
        check(&|s| s.grid.cell_size = 0.03, "grid.cell_size");
        check(&|s| s.furniture[0].center = (10.0, 1.0), "outside the room");
        check(&|s| s.furniture[0].levels.clear(), "levels of");
        check(&|s| s.furniture[0].levels = vec![5.0], "between the floor and the top");
        check(
            &|s| s.furniture.retain(|f| f.kind != FurnitureKind::BigShelf),
            "BigShelf",
        );
        check(&|s| s.objects.truncate(9), "object bowl");
        check(&|s| s.objects[1].object = s.objects[0].object, "object cup_blue");
        check(&|s| s.objects[1].body = s.objects[0].body.clone(), "rigid body name");
        check(&|s| s.zones[0].radius = 2.0, "overlap");
        check(&|s| s.zones.pop().map(|_| ()).unwrap_or(()), "a circle for each");
        check(&|s| s.way_points[0].at = (0.1, 0.1), "way point");
        check(&|s| s.zone_hysteresis = -0.1, "zone_hysteresis");
        check(
            &|s| {
                s.person.bodies.clear();
                s.person.bone = None;
            },
            "track",
        );
        assert!(
            Scene::from_ron("(name: \"x\")")
                .unwrap_err()
                .to_string()
                .contains("line")
        );
    }

    fn build(edit: &dyn Fn(&mut SceneSpec)) -> Result<Scene, SceneError> {
        let mut spec = lab_spec();
        edit(&mut spec);
        Scene::try_from(spec)
    }

    fn refused(edit: &dyn Fn(&mut SceneSpec), fragment: &str) {
        let e = build(edit).unwrap_err().to_string();
        assert!(e.contains(fragment), "expected {fragment:?} in: {e}");
    }

    /// The room's bounds hold at their edges and fail just past them.
    #[test]
    fn room_walls_grid_and_furniture_are_checked_at_their_edges() {
        // a size of zero is not positive
        refused(&|s| s.room.depth = 0.0, "room.depth = 0: must be positive and finite");
        refused(&|s| s.objects[3].radius = 0.0, "objects[3] (cup_green).radius = 0");
        // walls: none at all is allowed; negative, or half the room, is not
        assert!(build(&|s| s.room.wall_thickness = 0.0).is_ok());
        refused(&|s| s.room.wall_thickness = -0.01, "room.wall_thickness = -0.01");
        refused(&|s| s.room.wall_thickness = 2.0, "room.wall_thickness = 2");
        // a 1 m room with 0.4 m walls leaves 0.2 m inside: the walls pass, the table does not
        refused(
            &|s| {
                s.room.width = 1.0;
                s.room.depth = 1.0;
                s.room.wall_thickness = 0.4;
            },
            "furniture[0] (table).center",
        );
        // the cell must divide each side
        refused(&|s| s.room.width = 4.02, "grid.cell_size = 0.04: must divide");
        refused(&|s| s.room.depth = 4.02, "grid.cell_size = 0.04: must divide");
        // furniture may touch the walls, not pass them by a millimetre: the small shelf
        // (0.8 × 0.46) in the bottom-right corner, a chair (0.45 × 0.45) in the top-left
        for (i, center, inside) in [
            (4, (3.6, 0.23), true),
            (4, (3.601, 0.23), false),
            (4, (3.6, 0.229), false),
            (1, (0.225, 3.775), true),
            (1, (0.224, 3.775), false),
            (1, (0.225, 3.776), false),
        ] {
            let result = build(&|s| s.furniture[i].center = center);
            match result {
                Ok(_) => assert!(inside, "{i} at {center:?}"),
                Err(e) => {
                    assert!(!inside, "{i} at {center:?}: {e}");
                    assert!(e.to_string().contains("puts the footprint outside the room"), "{e}");
                }
            }
        }
    }

    /// The lab's table circle has radius 1.15 around (2.6, 2.5), the big shelf's 0.55 around
    /// (0.75, 2.5): 1.85 m apart, 1.8 m needed with the hysteresis of 0.05 m.
    #[test]
    fn levels_zones_way_points_and_the_person_are_checked_at_their_edges() {
        let chair = "a chair is not a surface";
        refused(&|s| s.furniture[1].levels = vec![0.45], chair);
        refused(&|s| s.furniture[1].accepts = Some(vec![ObjectKind::Cup]), chair);
        refused(
            &|s| s.furniture[0].levels = vec![0.0],
            "a level must lie between the floor and the top",
        );
        assert!(build(&|s| s.zone_hysteresis = 0.0).is_ok());
        // circles: 10 mm closer than needed overlap; a hysteresis of 0.07 m still fits
        refused(&|s| s.zones[1].center.0 = 0.81, "overlap");
        assert!(build(&|s| s.zones[1].center.0 = 0.79).is_ok());
        assert!(build(&|s| s.zone_hysteresis = 0.07).is_ok());
        refused(&|s| s.zone_hysteresis = 0.08, "overlap");
        // the away way point must clear every circle grown by the hysteresis: 0.53 m from
        // the small shelf's centre (radius 0.5) is within it, 0.56 m is not
        let away = |at: (f64, f64)| move |s: &mut SceneSpec| s.way_points[3].at = at;
        refused(
            &away((3.2 - 0.53, 0.75)),
            "zone Away at (2.67, 0.75) lies outside its zone",
        );
        assert!(build(&away((3.2 - 0.56, 0.75))).is_ok());
        // and lie strictly inside the walls (0.08 m), on every side
        for at in [
            (0.08, 0.9),
            (3.92, 0.9),
            (0.9, 0.08),
            (0.9, 3.92),
            (0.05, 0.9),
            (3.95, 0.9),
        ] {
            refused(&away(at), "lies outside its zone or the walls");
        }
        for at in [(0.081, 0.9), (3.919, 0.9), (0.9, 0.081), (0.9, 3.919)] {
            assert!(build(&away(at)).is_ok(), "{at:?}");
        }
        // the person needs a rigid body or a bone, not both
        assert!(build(&|s| s.person.bodies.clear()).is_ok());
        assert!(build(&|s| s.person.bone = None).is_ok());
    }

    #[test]
    fn a_grid_of_too_many_cells_is_an_error() {
        // 65 000 × 65 000 cells of 1 mm: each side fits a cell index, the whole does not
        let mut spec = lab_spec();
        spec.room.width = 65.0;
        spec.room.depth = 65.0;
        spec.grid.cell_size = 0.001;
        assert_eq!(
            Scene::try_from(spec).unwrap_err().to_string(),
            "scene: grid cells (65000 × 65000) = 4225000000: must be at most 4194304 (2^22): use a larger grid.cell_size"
        );
    }

    #[test]
    fn surfaces_are_found_by_footprint_and_level() {
        let s = Scene::lab();
        let t = s.surface(Location::Table).footprint().center();
        assert_eq!(
            s.surface_at(Point3::new(t.x, t.y, 0.76), 0.02, 0.03),
            Some(Location::Table)
        );
        assert_eq!(s.surface_at(Point3::new(t.x, t.y, 0.95), 0.02, 0.03), None);
        let b = s.surface(Location::BigShelf);
        let c = b.footprint().center();
        for &l in b.levels() {
            assert_eq!(
                s.surface_at(Point3::new(c.x, c.y, l), 0.02, 0.03),
                Some(Location::BigShelf)
            );
        }
        assert_eq!(s.surface_at(Point3::new(2.0, 0.3, 0.0), 0.02, 0.03), None);
    }
}
