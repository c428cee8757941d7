//! The vocabulary every level speaks: where objects are, where the person is, the 11-value
//! world state (thesis §4.3.1), the H1 state (§4.3.2), the H2 branch state (§4.3.3), and the
//! actions between them.
//!
//! Every state type has a lossless, checked conversion to and from a dense
//! [`StateId`], so that solvers see indices and users see typed states.
//!
//! # Counting the states
//!
//! - [`WorldState`]: every object is on one of three surfaces or held, at most one held, and
//!   the person is in one of four zones: `(3¹⁰ + 10·3⁹)·4 = (59 049 + 196 830)·4 = 1 023 516`
//!   states.
//! - [`H1State`] `[cupTable, cupShelves, plateTable, plateShelves, jugbowlTable,
//!   jugbowlShelves]` is defined only when nothing is held (at the boundary of two macro
//!   actions). Then every object is either on the table or on a shelf, so `cupTable +
//!   cupShelves = 4`, `plateTable + plateShelves = 4` and `jugbowlTable + jugbowlShelves = 2`;
//!   the shelf counts are determined by the table counts, and every table count is reachable
//!   (any object can be carried anywhere). That leaves `cupTable ∈ 0..=4`, `plateTable ∈
//!   0..=4`, `jugbowlTable ∈ 0..=2`: **5 · 5 · 3 = 75** states, the thesis's number. (Were
//!   states with a held object admitted, a held cup would give 4·5·3 = 60 more, a held plate
//!   60, a held jug or bowl 5·5·2 = 50, 245 in all; the thesis counts 75, so H1 is defined at
//!   macro-action boundaries only.) Each H1 state stands for many world states: the 3⁴ = 81
//!   placements of the cups split as `C(4,t)·2^(4−t)` over `cupTable = t`, likewise the
//!   plates, and `C(2,t)·2^(2−t)` for the jug and bowl: 81·81·9 = 59 049 placements with
//!   nothing held, times 4 zones.
//! - [`BranchState`] `[onTable, onBigShelf, onSmallShelf, zone, captured]` for one kind of
//!   `n` objects: with nothing captured the three counts sum to `n` (`C(n+2, 2)` ways), with
//!   one captured to `n − 1` (`C(n+1, 2)` ways), times 4 zones. Cups and plates (`n = 4`):
//!   `(15 + 10)·4 = 100`; jug and bowl (`n = 2`): `(6 + 3)·4 = 36`, the thesis's numbers.

use crate::error::SceneError;
use hirl_mdp::{ActionId, OptionId, StateId};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Where a movable object is (thesis §4.3.1): `Table = 0, BigShelf = 1, SmallShelf = 2,
/// Person = 3`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Location {
    /// On the table.
    Table = 0,
    /// On the big shelf.
    BigShelf = 1,
    /// On the small shelf.
    SmallShelf = 2,
    /// Held by the person.
    Person = 3,
}

impl Location {
    /// Every location, in the order of their values.
    pub const ALL: [Location; 4] = [
        Location::Table,
        Location::BigShelf,
        Location::SmallShelf,
        Location::Person,
    ];
    /// The three surfaces an object can rest on.
    pub const SURFACES: [Location; 3] = [Location::Table, Location::BigShelf, Location::SmallShelf];

    /// The thesis's value, `0..4`.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The location of value `i`, if `i < 4`.
    pub fn from_index(i: usize) -> Option<Location> {
        Location::ALL.get(i).copied()
    }

    /// Whether this is one of the two shelves (H1 counts them as one).
    pub fn is_shelf(self) -> bool {
        matches!(self, Location::BigShelf | Location::SmallShelf)
    }

    /// The zone in which the person must stand to grasp from or release onto this surface
    /// (`None` for [`Location::Person`]).
    pub fn zone(self) -> Option<Zone> {
        match self {
            Location::Table => Some(Zone::Table),
            Location::BigShelf => Some(Zone::BigShelf),
            Location::SmallShelf => Some(Zone::SmallShelf),
            Location::Person => None,
        }
    }

    /// A short lower-case name (`table`, `big_shelf`, `small_shelf`, `person`).
    pub fn name(self) -> &'static str {
        match self {
            Location::Table => "table",
            Location::BigShelf => "big_shelf",
            Location::SmallShelf => "small_shelf",
            Location::Person => "person",
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Where the person is (thesis §4.3.1, figure 4.7): circles around the table, the big shelf
/// and the small shelf, and `Away` everywhere else.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Zone {
    /// Near the table.
    Table = 0,
    /// Near the big shelf.
    BigShelf = 1,
    /// Near the small shelf.
    SmallShelf = 2,
    /// Anywhere else.
    Away = 3,
}

impl Zone {
    /// Every zone, in the order of their values.
    pub const ALL: [Zone; 4] = [Zone::Table, Zone::BigShelf, Zone::SmallShelf, Zone::Away];

    /// The thesis's value, `0..4`.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The zone of value `i`, if `i < 4`.
    pub fn from_index(i: usize) -> Option<Zone> {
        Zone::ALL.get(i).copied()
    }

    /// The surface one can grasp from or release onto in this zone (`None` when away: the
    /// thesis allows grasping and releasing only in the first three zones).
    pub fn surface(self) -> Option<Location> {
        match self {
            Zone::Table => Some(Location::Table),
            Zone::BigShelf => Some(Location::BigShelf),
            Zone::SmallShelf => Some(Location::SmallShelf),
            Zone::Away => None,
        }
    }

    /// A short lower-case name (`table`, `big_shelf`, `small_shelf`, `away`).
    pub fn name(self) -> &'static str {
        match self {
            Zone::Table => "table",
            Zone::BigShelf => "big_shelf",
            Zone::SmallShelf => "small_shelf",
            Zone::Away => "away",
        }
    }
}

impl fmt::Display for Zone {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The colour of a cup or plate. The thesis does not say which index is which colour; this
/// project numbers them in the order the task list names them: `cup1` is blue, `cup2` pink,
/// `cup3` red, `cup4` green, and the same for the plates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Color {
    /// Blue (index 0).
    Blue,
    /// Pink (index 1).
    Pink,
    /// Red (index 2).
    Red,
    /// Green (index 3).
    Green,
}

impl Color {
    /// The four colours, in index order.
    pub const ALL: [Color; 4] = [Color::Blue, Color::Pink, Color::Red, Color::Green];

    /// The index `0..4`.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Color::Blue => "blue",
            Color::Pink => "pink",
            Color::Red => "red",
            Color::Green => "green",
        }
    }
}

/// The three kinds the hierarchy distinguishes: cups, plates, and the jug and bowl (which
/// are interchangeable when setting a table, thesis §4.3.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum ObjectKind {
    /// The four cups.
    Cup,
    /// The four plates.
    Plate,
    /// The jug and the bowl.
    JugBowl,
}

impl ObjectKind {
    /// The three kinds.
    pub const ALL: [ObjectKind; 3] = [ObjectKind::Cup, ObjectKind::Plate, ObjectKind::JugBowl];

    /// How many objects of this kind exist (4, 4, 2).
    pub fn count(self) -> u8 {
        match self {
            ObjectKind::Cup | ObjectKind::Plate => 4,
            ObjectKind::JugBowl => 2,
        }
    }

    /// The index `0..3`.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The objects of this kind, in world-state order.
    pub fn objects(self) -> impl Iterator<Item = Object> {
        Object::ALL.into_iter().filter(move |o| o.kind() == self)
    }

    /// The lower-case name (`cup`, `plate`, `jug_bowl`).
    pub fn name(self) -> &'static str {
        match self {
            ObjectKind::Cup => "cup",
            ObjectKind::Plate => "plate",
            ObjectKind::JugBowl => "jug_bowl",
        }
    }
}

/// One of the ten movable objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Object {
    /// A cup of the given colour.
    Cup(Color),
    /// A plate of the given colour.
    Plate(Color),
    /// The jug.
    Jug,
    /// The bowl.
    Bowl,
}

impl Object {
    /// The ten objects in world-state order: `cup1..cup4, plate1..plate4, jug, bowl`.
    pub const ALL: [Object; 10] = [
        Object::Cup(Color::Blue),
        Object::Cup(Color::Pink),
        Object::Cup(Color::Red),
        Object::Cup(Color::Green),
        Object::Plate(Color::Blue),
        Object::Plate(Color::Pink),
        Object::Plate(Color::Red),
        Object::Plate(Color::Green),
        Object::Jug,
        Object::Bowl,
    ];

    /// The position `0..10` of this object in a [`WorldState`].
    pub fn index(self) -> usize {
        match self {
            Object::Cup(c) => c.index(),
            Object::Plate(c) => 4 + c.index(),
            Object::Jug => 8,
            Object::Bowl => 9,
        }
    }

    /// The object at position `i` of a world state, if `i < 10`.
    pub fn from_index(i: usize) -> Option<Object> {
        Object::ALL.get(i).copied()
    }

    /// Its kind in the hierarchy.
    pub fn kind(self) -> ObjectKind {
        match self {
            Object::Cup(_) => ObjectKind::Cup,
            Object::Plate(_) => ObjectKind::Plate,
            Object::Jug | Object::Bowl => ObjectKind::JugBowl,
        }
    }

    /// Its colour (cups and plates only).
    pub fn color(self) -> Option<Color> {
        match self {
            Object::Cup(c) | Object::Plate(c) => Some(c),
            Object::Jug | Object::Bowl => None,
        }
    }

    /// A lower-case name: `cup_blue`, `plate_green`, `jug`, `bowl`.
    pub fn name(self) -> String {
        match self {
            Object::Cup(c) => format!("cup_{}", c.name()),
            Object::Plate(c) => format!("plate_{}", c.name()),
            Object::Jug => "jug".to_owned(),
            Object::Bowl => "bowl".to_owned(),
        }
    }
}

impl fmt::Display for Object {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl FromStr for Object {
    type Err = SceneError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Object::ALL
            .into_iter()
            .find(|o| o.name() == s.trim())
            .ok_or_else(|| SceneError::UnknownObject {
                name: s.trim().to_owned(),
            })
    }
}

/// Number of [`WorldState`]s: `(3¹⁰ + 10·3⁹)·4`.
const WORLD_CONFIGS_FREE: usize = 59_049; // 3^10
const WORLD_CONFIGS_HELD: usize = 19_683; // 3^9

/// The state of the environment (thesis §4.3.1): the location of each of the ten objects
/// `[cup1..cup4, plate1..plate4, jug, bowl]` and the zone of the person, at most one object
/// held.
///
/// It parses and prints exactly in the thesis's order, so that `2,2,2,2,1,1,1,1,1,1,2` means
/// what it means in the thesis (all cups on the small shelf, everything else on the big
/// shelf, the person near the small shelf):
///
/// ```
/// use hirl_scene::{Location, Object, WorldState, Zone};
///
/// let s: WorldState = "2,2,2,2,1,1,1,1,1,1,2".parse()?;
/// assert_eq!(s.location(Object::Jug), Location::BigShelf);
/// assert_eq!(s.zone(), Zone::SmallShelf);
/// assert_eq!(s.to_string(), "2,2,2,2,1,1,1,1,1,1,2");
/// assert_eq!(WorldState::from_id(s.to_id())?, s);
/// assert!("2,2,2,3,3,1,1,1,1,1,2".parse::<WorldState>().is_err()); // two held
/// # Ok::<(), hirl_scene::SceneError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct WorldState {
    locations: [Location; 10],
    zone: Zone,
}

impl WorldState {
    /// Number of world states, 1 023 516.
    pub const N_STATES: usize = (WORLD_CONFIGS_FREE + 10 * WORLD_CONFIGS_HELD) * 4;

    /// The state with these object locations and this zone.
    ///
    /// # Errors
    /// [`SceneError::TwoHeld`] if more than one object is at [`Location::Person`].
    pub fn new(locations: [Location; 10], zone: Zone) -> Result<WorldState, SceneError> {
        let mut held = locations
            .iter()
            .enumerate()
            .filter(|(_, l)| **l == Location::Person)
            .map(|(i, _)| Object::ALL[i]);
        if let (Some(first), Some(second)) = (held.next(), held.next()) {
            return Err(SceneError::TwoHeld {
                frame: None,
                first,
                second,
            });
        }
        Ok(WorldState { locations, zone })
    }

    /// The thesis's 11 values.
    ///
    /// # Errors
    /// [`SceneError::BadWorldState`] if a value is out of range, [`SceneError::TwoHeld`] if
    /// two objects are held.
    pub fn from_values(values: &[u8]) -> Result<WorldState, SceneError> {
        if values.len() != 11 {
            return Err(SceneError::BadWorldState {
                text: format!("{values:?}"),
                reason: format!("{} values, expected 11", values.len()),
            });
        }
        let mut locations = [Location::Table; 10];
        for (i, &v) in values[..10].iter().enumerate() {
            locations[i] = Location::from_index(v as usize).ok_or_else(|| SceneError::BadWorldState {
                text: format!("{values:?}"),
                reason: format!("value {} ({}) is {v}, a location must be 0..=3", i + 1, Object::ALL[i]),
            })?;
        }
        let zone = Zone::from_index(values[10] as usize).ok_or_else(|| SceneError::BadWorldState {
            text: format!("{values:?}"),
            reason: format!("value 11 (the person's zone) is {}, a zone must be 0..=3", values[10]),
        })?;
        WorldState::new(locations, zone)
    }

    /// The 11 values in the thesis's order.
    pub fn values(&self) -> [u8; 11] {
        let mut v = [0u8; 11];
        for (i, l) in self.locations.iter().enumerate() {
            v[i] = *l as u8;
        }
        v[10] = self.zone as u8;
        v
    }

    /// Where `object` is.
    pub fn location(&self, object: Object) -> Location {
        self.locations[object.index()]
    }

    /// Every object's location, in world-state order.
    pub fn locations(&self) -> &[Location; 10] {
        &self.locations
    }

    /// The person's zone.
    pub fn zone(&self) -> Zone {
        self.zone
    }

    /// The object the person holds, if any.
    pub fn held(&self) -> Option<Object> {
        self.locations
            .iter()
            .position(|l| *l == Location::Person)
            .map(|i| Object::ALL[i])
    }

    /// The same state with the person in `zone`.
    pub fn with_zone(&self, zone: Zone) -> WorldState {
        WorldState { zone, ..*self }
    }

    /// The same state with `object` at `location`.
    ///
    /// # Errors
    /// [`SceneError::TwoHeld`] if that would make two objects held.
    pub fn with_location(&self, object: Object, location: Location) -> Result<WorldState, SceneError> {
        let mut locations = self.locations;
        locations[object.index()] = location;
        WorldState::new(locations, self.zone)
    }

    /// How many objects of `kind` are at `location`.
    pub fn count(&self, kind: ObjectKind, location: Location) -> u8 {
        kind.objects().filter(|o| self.location(*o) == location).count() as u8
    }

    /// The dense id, `0..N_STATES`: `zone + 4·config`, where `config` numbers the
    /// placements with nothing held first (base 3 over the ten objects, object 1 least
    /// significant), then, for each held object in order, the base-3 placements of the
    /// other nine.
    pub fn to_id(&self) -> StateId {
        let config = match self.held() {
            None => base3(self.locations.iter().copied()),
            Some(h) => {
                let others = self
                    .locations
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != h.index())
                    .map(|(_, l)| *l);
                WORLD_CONFIGS_FREE + h.index() * WORLD_CONFIGS_HELD + base3(others)
            }
        };
        StateId::new(self.zone.index() + 4 * config)
    }

    /// The state of a dense id.
    ///
    /// # Errors
    /// [`SceneError::StateIdOutOfRange`] if `id ≥ N_STATES`.
    pub fn from_id(id: StateId) -> Result<WorldState, SceneError> {
        if id.index() >= Self::N_STATES {
            return Err(SceneError::StateIdOutOfRange {
                id,
                n_states: Self::N_STATES,
                what: "world states",
            });
        }
        let zone = Zone::ALL[id.index() % 4];
        let config = id.index() / 4;
        let mut locations = [Location::Table; 10];
        if config < WORLD_CONFIGS_FREE {
            let mut c = config;
            for l in locations.iter_mut() {
                *l = Location::SURFACES[c % 3];
                c /= 3;
            }
        } else {
            let rest = config - WORLD_CONFIGS_FREE;
            let held = rest / WORLD_CONFIGS_HELD;
            let mut c = rest % WORLD_CONFIGS_HELD;
            for (i, l) in locations.iter_mut().enumerate() {
                if i == held {
                    *l = Location::Person;
                } else {
                    *l = Location::SURFACES[c % 3];
                    c /= 3;
                }
            }
        }
        Ok(WorldState { locations, zone })
    }
}

fn base3(locations: impl Iterator<Item = Location>) -> usize {
    let mut acc = 0;
    let mut place = 1;
    for l in locations {
        acc += l.index() * place;
        place *= 3;
    }
    acc
}

impl fmt::Display for WorldState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.values();
        for (i, x) in v.iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            write!(f, "{x}")?;
        }
        Ok(())
    }
}

/// Parses comma-separated small integers, with optional surrounding brackets and spaces.
fn parse_values(text: &str, what: &'static str) -> Result<Vec<u8>, SceneError> {
    let trimmed = text.trim();
    let inner = trimmed
        .strip_prefix('[')
        .and_then(|t| t.strip_suffix(']'))
        .unwrap_or(trimmed);
    inner
        .split(',')
        .enumerate()
        .map(|(i, part)| {
            part.trim().parse::<u8>().map_err(|_| SceneError::ParseState {
                what,
                text: text.to_owned(),
                reason: format!("value {} is {:?}, not a small non-negative integer", i + 1, part.trim()),
            })
        })
        .collect()
}

impl FromStr for WorldState {
    type Err = SceneError;

    /// Parses `c1,c2,c3,c4,p1,p2,p3,p4,jug,bowl,zone` (brackets and spaces allowed).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let values = parse_values(s, "world state")?;
        WorldState::from_values(&values).map_err(|e| match e {
            SceneError::BadWorldState { reason, .. } => SceneError::BadWorldState {
                text: s.to_owned(),
                reason,
            },
            other => other,
        })
    }
}

impl Serialize for WorldState {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.values().serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for WorldState {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let values = Vec::<u8>::deserialize(deserializer)?;
        WorldState::from_values(&values).map_err(serde::de::Error::custom)
    }
}

/// The state of level H1 (thesis §4.3.2): `[cupTable, cupShelves, plateTable, plateShelves,
/// jugbowlTable, jugbowlShelves]`, defined when nothing is held. 75 states (see the module
/// documentation for the count).
///
/// ```
/// use hirl_scene::{H1State, MacroAction, WorldState};
///
/// let s: WorldState = "2,2,2,2,1,1,1,1,1,1,2".parse()?;
/// let h = H1State::from_world(&s).unwrap();
/// assert_eq!(h.to_string(), "[0,4,0,4,0,2]");
/// assert_eq!(H1State::TASK1_GOAL.to_string(), "[1,3,1,3,1,1]");
/// let next = h.apply(MacroAction::CupShelvesToTable).unwrap();
/// assert_eq!(next.values(), [1, 3, 0, 4, 0, 2]);
/// assert_eq!(H1State::all().count(), 75);
/// # Ok::<(), hirl_scene::SceneError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct H1State {
    on_table: [u8; 3],
}

impl H1State {
    /// Number of H1 states, 75.
    pub const N_STATES: usize = 75;

    /// The goal of task 1, "setting table for one person": `[1,3,1,3,1,1]`.
    pub const TASK1_GOAL: H1State = H1State { on_table: [1, 1, 1] };

    /// The state with this many cups, plates and jug/bowl on the table (the rest on the
    /// shelves).
    ///
    /// # Errors
    /// [`SceneError::BadH1State`] if a count exceeds the number of objects of its kind.
    pub fn new(cup_table: u8, plate_table: u8, jug_bowl_table: u8) -> Result<H1State, SceneError> {
        let on_table = [cup_table, plate_table, jug_bowl_table];
        for kind in ObjectKind::ALL {
            if on_table[kind.index()] > kind.count() {
                return Err(SceneError::BadH1State {
                    text: format!("{on_table:?}"),
                    reason: format!(
                        "{} {}s on the table, there are only {}",
                        on_table[kind.index()],
                        kind.name(),
                        kind.count()
                    ),
                });
            }
        }
        Ok(H1State { on_table })
    }

    /// The state from the thesis's six values.
    ///
    /// # Errors
    /// [`SceneError::BadH1State`] unless there are six values, each pair summing to the
    /// number of objects of its kind (4, 4, 2).
    pub fn from_values(values: &[u8]) -> Result<H1State, SceneError> {
        let bad = |reason: String| SceneError::BadH1State {
            text: format!("{values:?}"),
            reason,
        };
        if values.len() != 6 {
            return Err(bad(format!("{} values, expected 6", values.len())));
        }
        for kind in ObjectKind::ALL {
            let (t, s) = (values[2 * kind.index()], values[2 * kind.index() + 1]);
            if u16::from(t) + u16::from(s) != u16::from(kind.count()) {
                return Err(bad(format!(
                    "{}s: {t} on the table and {s} on the shelves, the two must sum to {} (nothing held)",
                    kind.name(),
                    kind.count()
                )));
            }
        }
        H1State::new(values[0], values[2], values[4])
    }

    /// The H1 state of a world state, `None` when an object is held (H1 is defined only
    /// between macro actions).
    pub fn from_world(state: &WorldState) -> Option<H1State> {
        if state.held().is_some() {
            return None;
        }
        Some(H1State {
            on_table: ObjectKind::ALL.map(|k| state.count(k, Location::Table)),
        })
    }

    /// The six values `[cupTable, cupShelves, plateTable, plateShelves, jugbowlTable,
    /// jugbowlShelves]`.
    pub fn values(&self) -> [u8; 6] {
        let mut v = [0; 6];
        for kind in ObjectKind::ALL {
            v[2 * kind.index()] = self.on_table[kind.index()];
            v[2 * kind.index() + 1] = kind.count() - self.on_table[kind.index()];
        }
        v
    }

    /// How many objects of `kind` are on the table.
    pub fn on_table(&self, kind: ObjectKind) -> u8 {
        self.on_table[kind.index()]
    }

    /// How many objects of `kind` are on the shelves.
    pub fn on_shelves(&self, kind: ObjectKind) -> u8 {
        kind.count() - self.on_table[kind.index()]
    }

    /// Whether `action` can start here (an object of its kind is at its source).
    pub fn is_available(&self, action: MacroAction) -> bool {
        self.apply(action).is_some()
    }

    /// The state after `action`, or `None` if nothing of its kind is at its source.
    pub fn apply(&self, action: MacroAction) -> Option<H1State> {
        let k = action.kind().index();
        let mut on_table = self.on_table;
        if action.to_table() {
            if on_table[k] >= action.kind().count() {
                return None;
            }
            on_table[k] += 1;
        } else {
            if on_table[k] == 0 {
                return None;
            }
            on_table[k] -= 1;
        }
        Some(H1State { on_table })
    }

    /// The dense id `cupTable + 5·plateTable + 25·jugbowlTable`.
    pub fn to_id(&self) -> StateId {
        let [c, p, j] = self.on_table.map(usize::from);
        StateId::new(c + 5 * p + 25 * j)
    }

    /// The state of a dense id.
    ///
    /// # Errors
    /// [`SceneError::StateIdOutOfRange`] if `id ≥ 75`.
    pub fn from_id(id: StateId) -> Result<H1State, SceneError> {
        if id.index() >= Self::N_STATES {
            return Err(SceneError::StateIdOutOfRange {
                id,
                n_states: Self::N_STATES,
                what: "H1 states",
            });
        }
        let i = id.index();
        Ok(H1State {
            on_table: [(i % 5) as u8, (i / 5 % 5) as u8, (i / 25) as u8],
        })
    }

    /// Every H1 state, in id order.
    pub fn all() -> impl ExactSizeIterator<Item = H1State> {
        StateId::all(Self::N_STATES).map(|id| H1State {
            on_table: [
                (id.index() % 5) as u8,
                (id.index() / 5 % 5) as u8,
                (id.index() / 25) as u8,
            ],
        })
    }
}

impl fmt::Display for H1State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.values();
        write!(f, "[{},{},{},{},{},{}]", v[0], v[1], v[2], v[3], v[4], v[5])
    }
}

impl FromStr for H1State {
    type Err = SceneError;
    /// Parses the six values, `[1,3,1,3,1,1]` or `1,3,1,3,1,1`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let values = parse_values(s, "H1 state")?;
        H1State::from_values(&values).map_err(|e| match e {
            SceneError::BadH1State { reason, .. } => SceneError::BadH1State {
                text: s.to_owned(),
                reason,
            },
            other => other,
        })
    }
}

impl Serialize for H1State {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.values().serialize(serializer)
    }
}

/// The six macro actions of level H1 (thesis table 4.2), each run by its own H2 branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum MacroAction {
    /// H21 `MoveCupTabletoShelves`.
    CupTableToShelves,
    /// H22 `MovePlateTabletoShelves`.
    PlateTableToShelves,
    /// H23 `MoveJBTabletoShelves`.
    JugBowlTableToShelves,
    /// H24 `MoveCupShelvestoTable`.
    CupShelvesToTable,
    /// H25 `MovePlateShelvestoTable`.
    PlateShelvesToTable,
    /// H26 `MoveJBShelvestoTable`.
    JugBowlShelvesToTable,
}

impl MacroAction {
    /// The six macro actions, in the order of table 4.2 (H21..H26).
    pub const ALL: [MacroAction; 6] = [
        MacroAction::CupTableToShelves,
        MacroAction::PlateTableToShelves,
        MacroAction::JugBowlTableToShelves,
        MacroAction::CupShelvesToTable,
        MacroAction::PlateShelvesToTable,
        MacroAction::JugBowlShelvesToTable,
    ];

    /// The index `0..6` (H21 is 0).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The macro action of index `i`, if `i < 6`.
    pub fn from_index(i: usize) -> Option<MacroAction> {
        MacroAction::ALL.get(i).copied()
    }

    /// As an option of the H1 SMDP.
    pub fn option_id(self) -> OptionId {
        OptionId::new(self.index())
    }

    /// The macro action of an H1 option id.
    ///
    /// # Errors
    /// [`SceneError::ActionIdOutOfRange`] if `id ≥ 6`.
    pub fn from_option_id(id: OptionId) -> Result<MacroAction, SceneError> {
        MacroAction::from_index(id.index()).ok_or(SceneError::ActionIdOutOfRange {
            id: id.index(),
            n_actions: 6,
            what: "macro actions",
        })
    }

    /// As a primitive action of an H1 MDP.
    pub fn action_id(self) -> ActionId {
        ActionId::new(self.index())
    }

    /// The macro action of an H1 action id.
    ///
    /// # Errors
    /// [`SceneError::ActionIdOutOfRange`] if `id ≥ 6`.
    pub fn from_action_id(id: ActionId) -> Result<MacroAction, SceneError> {
        MacroAction::from_index(id.index()).ok_or(SceneError::ActionIdOutOfRange {
            id: id.index(),
            n_actions: 6,
            what: "macro actions",
        })
    }

    /// The kind of object it moves.
    pub fn kind(self) -> ObjectKind {
        match self {
            MacroAction::CupTableToShelves | MacroAction::CupShelvesToTable => ObjectKind::Cup,
            MacroAction::PlateTableToShelves | MacroAction::PlateShelvesToTable => ObjectKind::Plate,
            MacroAction::JugBowlTableToShelves | MacroAction::JugBowlShelvesToTable => ObjectKind::JugBowl,
        }
    }

    /// Whether it brings an object to the table (H24–H26) rather than away (H21–H23).
    pub fn to_table(self) -> bool {
        self.index() >= 3
    }

    /// The macro action that carries an object of `kind` from `from` to `to`, if that move
    /// is one of the six (table ↔ shelf; shelf ↔ shelf and table → table are not).
    pub fn for_move(kind: ObjectKind, from: Location, to: Location) -> Option<MacroAction> {
        let base = match (from, to) {
            (Location::Table, t) if t.is_shelf() => 0,
            (f, Location::Table) if f.is_shelf() => 3,
            _ => return None,
        };
        MacroAction::from_index(base + kind.index())
    }

    /// Whether `location` is a source of this macro action (where its object is grasped).
    pub fn is_source(self, location: Location) -> bool {
        if self.to_table() {
            location.is_shelf()
        } else {
            location == Location::Table
        }
    }

    /// Whether `location` is a destination of this macro action (where its object is
    /// released).
    pub fn is_destination(self, location: Location) -> bool {
        if self.to_table() {
            location == Location::Table
        } else {
            location.is_shelf()
        }
    }

    /// The branch's name in the thesis, `H21`..`H26`.
    pub fn branch_name(self) -> &'static str {
        ["H21", "H22", "H23", "H24", "H25", "H26"][self.index()]
    }

    /// The thesis's name of the macro action (table 4.2).
    pub fn thesis_name(self) -> &'static str {
        [
            "MoveCupTabletoShelves",
            "MovePlateTabletoShelves",
            "MoveJBTabletoShelves",
            "MoveCupShelvestoTable",
            "MovePlateShelvestoTable",
            "MoveJBShelvestoTable",
        ][self.index()]
    }
}

impl fmt::Display for MacroAction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.branch_name())
    }
}

/// The state of an H2 branch (thesis §4.3.3): `[onTable, onBigShelf, onSmallShelf, zone,
/// captured]` for the objects of one kind. 100 states for cups and plates, 36 for the jug and
/// bowl (see the module documentation).
///
/// ```
/// use hirl_scene::{BranchAction, BranchState, MacroAction, ObjectKind, Zone};
///
/// // the example of thesis table 4.4: a cup taken from the table to the small shelf
/// let s = BranchState::new(ObjectKind::Cup, 3, 0, 1, Zone::SmallShelf, false)?;
/// let s = s.apply(MacroAction::CupTableToShelves, BranchAction::MoveTo(Zone::Table)).unwrap();
/// let s = s.apply(MacroAction::CupTableToShelves, BranchAction::Grasp).unwrap();
/// assert_eq!(s.to_string(), "[2,0,1,0,1]");
/// let s = s.apply(MacroAction::CupTableToShelves, BranchAction::MoveTo(Zone::SmallShelf)).unwrap();
/// let s = s.apply(MacroAction::CupTableToShelves, BranchAction::Release).unwrap();
/// assert_eq!(s.to_string(), "[2,0,2,2,0]");
/// assert_eq!(BranchState::n_states(ObjectKind::Cup), 100);
/// assert_eq!(BranchState::n_states(ObjectKind::JugBowl), 36);
/// # Ok::<(), hirl_scene::SceneError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct BranchState {
    kind: ObjectKind,
    counts: [u8; 3],
    zone: Zone,
    captured: bool,
}

impl BranchState {
    /// The state with these counts on the table, big shelf and small shelf, the person in
    /// `zone`, and an object of the kind held or not.
    ///
    /// # Errors
    /// [`SceneError::BadBranchState`] unless the counts plus the held object make the number
    /// of objects of the kind.
    pub fn new(
        kind: ObjectKind,
        on_table: u8,
        on_big_shelf: u8,
        on_small_shelf: u8,
        zone: Zone,
        captured: bool,
    ) -> Result<BranchState, SceneError> {
        let total = u16::from(on_table) + u16::from(on_big_shelf) + u16::from(on_small_shelf) + u16::from(captured);
        if total != u16::from(kind.count()) {
            return Err(SceneError::BadBranchState {
                kind,
                text: format!(
                    "[{on_table},{on_big_shelf},{on_small_shelf},{},{}]",
                    zone.index(),
                    u8::from(captured)
                ),
                reason: format!(
                    "the counts and the captured object make {total} {}s, there are {}",
                    kind.name(),
                    kind.count()
                ),
            });
        }
        Ok(BranchState {
            kind,
            counts: [on_table, on_big_shelf, on_small_shelf],
            zone,
            captured,
        })
    }

    /// The state of branch kind `kind` seen in a world state: `captured` when the held
    /// object is of that kind (an object of another kind in the hand is not counted).
    pub fn from_world(state: &WorldState, kind: ObjectKind) -> BranchState {
        BranchState {
            kind,
            counts: [Location::Table, Location::BigShelf, Location::SmallShelf].map(|l| state.count(kind, l)),
            zone: state.zone(),
            captured: state.held().is_some_and(|o| o.kind() == kind),
        }
    }

    /// Number of states of the branches of `kind`: 100 for cups and plates, 36 for the jug
    /// and bowl.
    pub fn n_states(kind: ObjectKind) -> usize {
        let n = usize::from(kind.count());
        (pairs_up_to(n) + pairs_up_to(n - 1)) * 4
    }

    /// The kind of object the branch moves.
    pub fn kind(&self) -> ObjectKind {
        self.kind
    }

    /// Objects of the kind on `location` (0 for [`Location::Person`]; see
    /// [`BranchState::captured`]).
    pub fn count(&self, location: Location) -> u8 {
        match location {
            Location::Person => u8::from(self.captured),
            l => self.counts[l.index()],
        }
    }

    /// The person's zone.
    pub fn zone(&self) -> Zone {
        self.zone
    }

    /// Whether an object of the kind is held.
    pub fn captured(&self) -> bool {
        self.captured
    }

    /// The five values `[onTable, onBigShelf, onSmallShelf, zone, captured]`.
    pub fn values(&self) -> [u8; 5] {
        [
            self.counts[0],
            self.counts[1],
            self.counts[2],
            self.zone as u8,
            u8::from(self.captured),
        ]
    }

    /// The dense id, `0..n_states(kind)`: `zone + 4·c`, where `c` numbers the
    /// `(onTable, onBigShelf)` pairs in lexicographic order, those with nothing captured
    /// first.
    pub fn to_id(&self) -> StateId {
        let n = usize::from(self.kind.count());
        let (m, offset) = if self.captured { (n - 1, pairs_up_to(n)) } else { (n, 0) };
        let t = usize::from(self.counts[0]);
        let b = usize::from(self.counts[1]);
        // pairs (t', b') with t' < t: sum over t' of (m − t' + 1)
        let before: usize = (0..t).map(|tp| m - tp + 1).sum();
        StateId::new(self.zone.index() + 4 * (offset + before + b))
    }

    /// The state of a dense id of the branches of `kind`.
    ///
    /// # Errors
    /// [`SceneError::StateIdOutOfRange`] if `id ≥ n_states(kind)`.
    pub fn from_id(kind: ObjectKind, id: StateId) -> Result<BranchState, SceneError> {
        let n_states = Self::n_states(kind);
        if id.index() >= n_states {
            return Err(SceneError::StateIdOutOfRange {
                id,
                n_states,
                what: "branch states",
            });
        }
        let n = usize::from(kind.count());
        let zone = Zone::ALL[id.index() % 4];
        let mut c = id.index() / 4;
        let (m, captured) = if c < pairs_up_to(n) {
            (n, false)
        } else {
            c -= pairs_up_to(n);
            (n - 1, true)
        };
        let mut t = 0;
        while c > m - t {
            c -= m - t + 1;
            t += 1;
        }
        let b = c;
        let s = m - t - b;
        Ok(BranchState {
            kind,
            counts: [t as u8, b as u8, s as u8],
            zone,
            captured,
        })
    }

    /// Every state of the branches of `kind`, in id order.
    pub fn all(kind: ObjectKind) -> impl ExactSizeIterator<Item = BranchState> {
        StateId::all(Self::n_states(kind)).map(move |id| match Self::from_id(kind, id) {
            Ok(s) => s,
            Err(_) => unreachable!("ids below n_states decode"),
        })
    }

    /// The state after `action` in the branch of `macro_action`, or `None` where the action
    /// is not possible: a move to the zone the person is in; a grasp with something in the
    /// hand, away from the zone of a source of the macro action, or with nothing of the kind
    /// there; a release with nothing in the hand or away from the zone of a destination.
    /// A macro action of another kind gives `None` for every action.
    pub fn apply(&self, macro_action: MacroAction, action: BranchAction) -> Option<BranchState> {
        if macro_action.kind() != self.kind {
            return None;
        }
        let mut next = *self;
        match action {
            BranchAction::MoveTo(zone) => {
                if zone == self.zone {
                    return None;
                }
                next.zone = zone;
            }
            BranchAction::Grasp => {
                let surface = self.zone.surface()?;
                if self.captured || !macro_action.is_source(surface) || self.counts[surface.index()] == 0 {
                    return None;
                }
                next.counts[surface.index()] -= 1;
                next.captured = true;
            }
            BranchAction::Release => {
                let surface = self.zone.surface()?;
                if !self.captured || !macro_action.is_destination(surface) {
                    return None;
                }
                next.counts[surface.index()] += 1;
                next.captured = false;
            }
        }
        Some(next)
    }
}

/// Pairs `(t, b)` with `t + b ≤ m`: `C(m + 2, 2)`.
fn pairs_up_to(m: usize) -> usize {
    (m + 1) * (m + 2) / 2
}

impl fmt::Display for BranchState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.values();
        write!(f, "[{},{},{},{},{}]", v[0], v[1], v[2], v[3], v[4])
    }
}

impl Serialize for BranchState {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.values().serialize(serializer)
    }
}

/// An action of an H2 branch (thesis §4.3.3): walk to a zone, grasp from the surface of the
/// current zone, release onto it. The thesis lists the moves to the table and the two
/// shelves; `MoveTo(Away)` is here too because demonstrations pass through the away zone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum BranchAction {
    /// Walk to a zone (`MovetoTable`, `MovetoBigShelf`, `MovetoSmallShelf`, or away).
    MoveTo(Zone),
    /// Grasp an object of the branch's kind from the surface of the current zone.
    Grasp,
    /// Release the held object onto the surface of the current zone.
    Release,
}

impl BranchAction {
    /// The six actions, in id order: the four moves (by zone), grasp, release.
    pub const ALL: [BranchAction; 6] = [
        BranchAction::MoveTo(Zone::Table),
        BranchAction::MoveTo(Zone::BigShelf),
        BranchAction::MoveTo(Zone::SmallShelf),
        BranchAction::MoveTo(Zone::Away),
        BranchAction::Grasp,
        BranchAction::Release,
    ];

    /// The dense index `0..6`.
    pub fn index(self) -> usize {
        match self {
            BranchAction::MoveTo(z) => z.index(),
            BranchAction::Grasp => 4,
            BranchAction::Release => 5,
        }
    }

    /// As an action id.
    pub fn action_id(self) -> ActionId {
        ActionId::new(self.index())
    }

    /// The action of an id.
    ///
    /// # Errors
    /// [`SceneError::ActionIdOutOfRange`] if `id ≥ 6`.
    pub fn from_action_id(id: ActionId) -> Result<BranchAction, SceneError> {
        BranchAction::ALL
            .get(id.index())
            .copied()
            .ok_or(SceneError::ActionIdOutOfRange {
                id: id.index(),
                n_actions: 6,
                what: "branch actions",
            })
    }

    /// The action that leads from `a` to `b` in one step, if there is one.
    pub fn between(macro_action: MacroAction, a: &BranchState, b: &BranchState) -> Option<BranchAction> {
        BranchAction::ALL
            .into_iter()
            .find(|act| a.apply(macro_action, *act).as_ref() == Some(b))
    }
}

impl fmt::Display for BranchAction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BranchAction::MoveTo(z) => write!(f, "move_to_{}", z.name()),
            BranchAction::Grasp => f.write_str("grasp"),
            BranchAction::Release => f.write_str("release"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locations_and_zones_print_their_names() {
        let locations: Vec<String> = Location::ALL.iter().map(Location::to_string).collect();
        assert_eq!(locations, ["table", "big_shelf", "small_shelf", "person"]);
        let zones: Vec<String> = Zone::ALL.iter().map(Zone::to_string).collect();
        assert_eq!(zones, ["table", "big_shelf", "small_shelf", "away"]);
        for l in Location::ALL {
            assert_eq!(l.name(), l.to_string());
        }
        for z in Zone::ALL {
            assert_eq!(z.name(), z.to_string());
        }
        let kinds: Vec<&str> = ObjectKind::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(kinds, ["cup", "plate", "jug_bowl"]);
    }

    /// With 4 cups, 0 plates and 1 of the jug and bowl on the table, no cup can come to the
    /// table and no plate leave it; the jug or bowl can go either way.
    #[test]
    fn a_macro_action_is_available_where_its_kind_is_at_its_source() {
        let h = H1State::new(4, 0, 1).unwrap();
        let available: Vec<MacroAction> = MacroAction::ALL.into_iter().filter(|m| h.is_available(*m)).collect();
        assert_eq!(
            available,
            [
                MacroAction::CupTableToShelves,
                MacroAction::JugBowlTableToShelves,
                MacroAction::PlateShelvesToTable,
                MacroAction::JugBowlShelvesToTable,
            ]
        );
        for h in H1State::all() {
            for m in MacroAction::ALL {
                assert_eq!(h.is_available(m), h.apply(m).is_some(), "{h} {m}");
            }
        }
    }

    #[test]
    fn macro_actions_have_the_thesis_names() {
        let names: Vec<(String, &str)> = MacroAction::ALL
            .into_iter()
            .map(|m| (m.to_string(), m.thesis_name()))
            .collect();
        assert_eq!(
            names,
            [
                ("H21".to_owned(), "MoveCupTabletoShelves"),
                ("H22".to_owned(), "MovePlateTabletoShelves"),
                ("H23".to_owned(), "MoveJBTabletoShelves"),
                ("H24".to_owned(), "MoveCupShelvestoTable"),
                ("H25".to_owned(), "MovePlateShelvestoTable"),
                ("H26".to_owned(), "MoveJBShelvestoTable"),
            ]
        );
        for m in MacroAction::ALL {
            assert_eq!(m.branch_name(), m.to_string());
        }
        let actions: Vec<String> = BranchAction::ALL.iter().map(BranchAction::to_string).collect();
        assert_eq!(
            actions,
            [
                "move_to_table",
                "move_to_big_shelf",
                "move_to_small_shelf",
                "move_to_away",
                "grasp",
                "release"
            ]
        );
    }

    /// A cup is grasped only from a source of the macro action: on the way to the shelves
    /// not from a shelf, on the way to the table not from the table, though cups are there.
    #[test]
    fn a_grasp_takes_only_from_a_source_of_the_macro_action() {
        let at = |zone: Zone| BranchState::new(ObjectKind::Cup, 1, 1, 2, zone, false).unwrap();
        for (m, zone, grasps) in [
            (MacroAction::CupTableToShelves, Zone::Table, true),
            (MacroAction::CupTableToShelves, Zone::BigShelf, false),
            (MacroAction::CupTableToShelves, Zone::SmallShelf, false),
            (MacroAction::CupShelvesToTable, Zone::Table, false),
            (MacroAction::CupShelvesToTable, Zone::BigShelf, true),
            (MacroAction::CupShelvesToTable, Zone::SmallShelf, true),
        ] {
            let next = at(zone).apply(m, BranchAction::Grasp);
            assert_eq!(next.is_some(), grasps, "{m} in {zone}");
            // every surface is either a source or a destination; the person is neither
            for l in Location::SURFACES {
                assert_ne!(m.is_source(l), m.is_destination(l), "{m} {l}");
            }
            assert!(!m.is_source(Location::Person) && !m.is_destination(Location::Person));
        }
    }

    #[test]
    fn objects_are_numbered_and_coloured_in_world_state_order() {
        for (i, o) in Object::ALL.into_iter().enumerate() {
            assert_eq!(Object::from_index(i), Some(o));
            assert_eq!(o.index(), i);
            assert_eq!(o.color(), (i < 8).then(|| Color::ALL[i % 4]), "{o}");
        }
        assert_eq!(Object::from_index(10), None);
    }

    #[test]
    fn every_world_state_id_round_trips() {
        let mut held = 0usize;
        for id in StateId::all(WorldState::N_STATES) {
            let s = WorldState::from_id(id).unwrap();
            assert_eq!(s.to_id(), id);
            held += usize::from(s.held().is_some());
        }
        assert_eq!(WorldState::N_STATES, 1_023_516);
        assert_eq!(held, 10 * WORLD_CONFIGS_HELD * 4);
        assert!(WorldState::from_id(StateId::new(WorldState::N_STATES)).is_err());
    }

    #[test]
    fn world_states_parse_and_print_in_the_thesis_order() {
        for text in [
            "2,2,2,2,1,1,1,1,1,1,2",
            "2,1,1,2,1,1,1,1,0,1,1",
            "0,0,0,0,1,1,1,1,1,0,1",
            "0,1,1,2,2,3,1,0,0,1,3",
        ] {
            let s: WorldState = text.parse().unwrap();
            assert_eq!(s.to_string(), text);
        }
        let s: WorldState = "[0, 1, 1, 2, 2, 3, 1, 0, 0, 1, 3]".parse().unwrap();
        assert_eq!(s.held(), Some(Object::Plate(Color::Pink)));
        assert_eq!(s.zone(), Zone::Away);
        assert_eq!(s.location(Object::Cup(Color::Green)), Location::SmallShelf);
        assert_eq!(s.count(ObjectKind::Plate, Location::BigShelf), 1);
    }

    #[test]
    fn bad_world_states_are_rejected_with_the_reason() {
        let check = |text: &str, fragment: &str| {
            let e = text.parse::<WorldState>().unwrap_err().to_string();
            assert!(e.contains(fragment), "{text}: {e}");
        };
        check("2,2,2,2,1,1,1,1,1,1", "10 values");
        check("2,2,2,2,1,1,1,1,1,1,2,0", "12 values");
        check("2,2,2,2,4,1,1,1,1,1,2", "value 5");
        check("2,2,2,2,1,1,1,1,1,1,4", "zone");
        check("2,2,2,3,3,1,1,1,1,1,2", "cup_green");
        check("2,2,x,2,1,1,1,1,1,1,2", "value 3");
        check("2,2,-1,2,1,1,1,1,1,1,2", "value 3");
    }

    #[test]
    fn h1_has_75_states_and_every_id_round_trips() {
        let all: Vec<H1State> = H1State::all().collect();
        assert_eq!(all.len(), 75);
        for (i, h) in all.iter().enumerate() {
            assert_eq!(h.to_id(), StateId::new(i));
            assert_eq!(H1State::from_id(StateId::new(i)).unwrap(), *h);
            assert_eq!(h.to_string().parse::<H1State>().unwrap(), *h);
        }
        assert!(H1State::from_id(StateId::new(75)).is_err());
    }

    #[test]
    fn the_75_h1_states_are_exactly_the_projections_of_states_with_nothing_held() {
        // count the distinct vectors over all placements with nothing held
        let mut seen = std::collections::BTreeMap::new();
        for id in StateId::all(WorldState::N_STATES) {
            let s = WorldState::from_id(id).unwrap();
            match H1State::from_world(&s) {
                Some(h) => *seen.entry(h.values()).or_insert(0usize) += 1,
                None => assert!(s.held().is_some()),
            }
        }
        assert_eq!(seen.len(), 75);
        assert_eq!(seen.values().sum::<usize>(), WORLD_CONFIGS_FREE * 4);
        // cupTable = 1, plateTable = 1, jbTable = 1: C(4,1)2³ · C(4,1)2³ · C(2,1)2 · 4 zones
        assert_eq!(seen[&[1, 3, 1, 3, 1, 1]], 32 * 32 * 4 * 4);
    }

    #[test]
    fn h1_examples_of_the_thesis() {
        // table 4.3
        let seq = [
            "[4,0,1,3,0,2]",
            "[4,0,1,3,1,1]",
            "[3,1,1,3,1,1]",
            "[2,2,1,3,1,1]",
            "[1,3,1,3,1,1]",
        ];
        let states: Vec<H1State> = seq.iter().map(|t| t.parse().unwrap()).collect();
        assert_eq!(states[0].apply(MacroAction::JugBowlShelvesToTable), Some(states[1]));
        for w in states[1..].windows(2) {
            assert_eq!(w[0].apply(MacroAction::CupTableToShelves), Some(w[1]));
        }
        assert_eq!(states[4], H1State::TASK1_GOAL);
        assert!("[1,3,1,3,1,2]".parse::<H1State>().is_err());
        assert!("[5,0,1,3,1,1]".parse::<H1State>().is_err());
        assert_eq!(
            H1State::new(0, 0, 0).unwrap().apply(MacroAction::CupTableToShelves),
            None
        );
        assert_eq!(
            H1State::new(4, 4, 2).unwrap().apply(MacroAction::CupShelvesToTable),
            None
        );
    }

    #[test]
    fn branch_states_count_100_and_36_and_every_id_round_trips() {
        for (kind, n) in [
            (ObjectKind::Cup, 100),
            (ObjectKind::Plate, 100),
            (ObjectKind::JugBowl, 36),
        ] {
            assert_eq!(BranchState::n_states(kind), n);
            let all: Vec<BranchState> = BranchState::all(kind).collect();
            assert_eq!(all.len(), n);
            let distinct: std::collections::BTreeSet<[u8; 5]> = all.iter().map(|s| s.values()).collect();
            assert_eq!(distinct.len(), n);
            for (i, s) in all.iter().enumerate() {
                assert_eq!(s.to_id(), StateId::new(i), "{s}");
                let v = s.values();
                let again = BranchState::new(kind, v[0], v[1], v[2], Zone::ALL[v[3] as usize], v[4] == 1).unwrap();
                assert_eq!(again, *s);
            }
            assert!(BranchState::from_id(kind, StateId::new(n)).is_err());
        }
        assert!(BranchState::new(ObjectKind::Cup, 3, 0, 1, Zone::Table, true).is_err());
        assert!(BranchState::new(ObjectKind::JugBowl, 1, 0, 0, Zone::Table, false).is_err());
    }

    #[test]
    fn branch_states_of_every_world_state_are_valid() {
        for id in (0..WorldState::N_STATES).step_by(997) {
            let s = WorldState::from_id(StateId::new(id)).unwrap();
            for kind in ObjectKind::ALL {
                let b = BranchState::from_world(&s, kind);
                let v = b.values();
                assert!(BranchState::new(kind, v[0], v[1], v[2], b.zone(), b.captured()).is_ok());
                assert_eq!(BranchState::from_id(kind, b.to_id()).unwrap(), b);
            }
        }
    }

    #[test]
    fn branch_actions_follow_the_rules_of_their_macro_action() {
        let m = MacroAction::CupShelvesToTable;
        let s = BranchState::new(ObjectKind::Cup, 0, 2, 2, Zone::Table, false).unwrap();
        assert_eq!(s.apply(m, BranchAction::Grasp), None, "no cup source at the table");
        assert_eq!(s.apply(m, BranchAction::MoveTo(Zone::Table)), None, "already there");
        let at_shelf = s.apply(m, BranchAction::MoveTo(Zone::BigShelf)).unwrap();
        let held = at_shelf.apply(m, BranchAction::Grasp).unwrap();
        assert_eq!(held.values(), [0, 1, 2, 1, 1]);
        assert_eq!(
            held.apply(m, BranchAction::Release),
            None,
            "shelf is not a destination of H24"
        );
        assert_eq!(held.apply(m, BranchAction::Grasp), None, "one at a time");
        let back = held.apply(m, BranchAction::MoveTo(Zone::Table)).unwrap();
        assert_eq!(back.apply(m, BranchAction::Release).unwrap().values(), [1, 1, 2, 0, 0]);
        assert_eq!(
            s.apply(MacroAction::PlateShelvesToTable, BranchAction::MoveTo(Zone::Away)),
            None
        );
        let away = s.apply(m, BranchAction::MoveTo(Zone::Away)).unwrap();
        assert_eq!(away.apply(m, BranchAction::Grasp), None);
        for a in BranchAction::ALL {
            assert_eq!(BranchAction::from_action_id(a.action_id()).unwrap(), a);
        }
        assert_eq!(BranchAction::between(m, &at_shelf, &held), Some(BranchAction::Grasp));
    }

    #[test]
    fn macro_actions_of_moves() {
        use Location::*;
        assert_eq!(
            MacroAction::for_move(ObjectKind::Cup, Table, SmallShelf),
            Some(MacroAction::CupTableToShelves)
        );
        assert_eq!(
            MacroAction::for_move(ObjectKind::JugBowl, BigShelf, Table),
            Some(MacroAction::JugBowlShelvesToTable)
        );
        assert_eq!(MacroAction::for_move(ObjectKind::Plate, BigShelf, SmallShelf), None);
        assert_eq!(MacroAction::for_move(ObjectKind::Plate, Table, Table), None);
        for m in MacroAction::ALL {
            assert_eq!(MacroAction::from_option_id(m.option_id()).unwrap(), m);
            assert_eq!(MacroAction::from_action_id(m.action_id()).unwrap(), m);
        }
        assert!(MacroAction::from_option_id(OptionId::new(6)).is_err());
    }

    #[test]
    fn objects_are_named_and_ordered() {
        for (i, o) in Object::ALL.iter().enumerate() {
            assert_eq!(o.index(), i);
            assert_eq!(o.name().parse::<Object>().unwrap(), *o);
        }
        assert!("cup_purple".parse::<Object>().is_err());
        assert_eq!(ObjectKind::Cup.objects().count(), 4);
        assert_eq!(
            ObjectKind::JugBowl.objects().collect::<Vec<_>>(),
            vec![Object::Jug, Object::Bowl]
        );
    }
}
