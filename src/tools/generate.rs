//! `hri-bench generate`: whole cases sampled from a grammar of behaviour, each written as a
//! concrete scenario file (every number fixed, its seed recorded) that `run` accepts.
//!
//! A case holds one to four people; at most one intends to interact. Intending people approach
//! — straight, diagonally, on a curve, hesitating, deciding late or after passing by (turning
//! to the robot without stopping), or as one of a pair — slow, at a walk or briskly, and stop
//! 0.8–2 m from the robot; the truth's onset is the start of the action where the grammar's
//! decision falls. The others pass near or far,
//! look and leave, walk toward the robot and veer off, loiter, stand close looking elsewhere,
//! wave to someone else or walk away. The cues a detector may lean on — looking at the robot,
//! smiling, waving — are drawn for every person with the same probabilities whether or not
//! they intend ([`CUE_LOOK`], [`CUE_SMILE`], [`CUE_WAVE`]), so a cue says nothing of intent by
//! construction; [`CueTable`] measures it.
//!
//! Every sampled case is bound before it is kept ([`binding_problems`], the suites'
//! strictness): a case a detector could not be judged on is drawn again from the same stream.
//!
//! Every world also draws its light (direction, strength, colour, ambient) and its camera
//! sensor (gain, read and shot noise). Passers show their cues as overlays: a glance held
//! 0.8–2 s, a smile or a wave that starts as they come near and goes on while they walk past.
//! What the scenario language cannot say yet is not sampled: a phone or a companion's
//! conversation (a person "busy" looks at a point beside them).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hri_intent::DetectorConfig;
use hri_sim::human::HumanAssets;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::running::binding::{Strictness, binding_problems};
use crate::running::cases::load_cases;

/// Probability that a person looks at the robot, with or without intent.
pub const CUE_LOOK: f64 = 0.5;
/// Probability that a person smiles, with or without intent.
pub const CUE_SMILE: f64 = 0.35;
/// Probability that a person waves, with or without intent.
pub const CUE_WAVE: f64 = 0.2;

/// Draws of one case before it is given up (each failed binding draws again).
const ATTEMPTS: usize = 40;

/// What to generate.
#[derive(Debug, Clone)]
pub struct GenerateOptions {
    /// Cases.
    pub count: usize,
    /// Seed of every draw.
    pub seed: u64,
    /// Folder for the scenario files and `generated.json`.
    pub out: PathBuf,
    /// At most this many people in a case (1–4).
    pub max_people: usize,
    /// Camera faults written into every case (`--faults` syntax), if any.
    pub faults: Option<String>,
}

/// One person as the grammar drew them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DrawnPerson {
    /// The behaviour (`approach-straight`, `pass-near`, …).
    pub behaviour: String,
    /// Whether they intend to interact.
    pub intends: bool,
    /// Looks at the robot at some point.
    pub looks: bool,
    /// Smiles.
    pub smiles: bool,
    /// Waves.
    pub waves: bool,
}

/// One generated case.
#[derive(Debug, Clone, Serialize)]
pub struct GeneratedCase {
    /// The scenario file.
    pub file: PathBuf,
    /// The case's seed (in its file too).
    pub seed: u64,
    /// Its people.
    pub people: Vec<DrawnPerson>,
    /// Draws refused by the binding check before this one.
    pub rejected: usize,
}

/// How often each cue comes with and without intent.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct CueTable {
    /// People who intend.
    pub intending: usize,
    /// People who do not.
    pub not_intending: usize,
    /// Share of each cue among the intending: look, smile, wave.
    pub with_intent: [f64; 3],
    /// Share of each cue among the others.
    pub without_intent: [f64; 3],
}

impl CueTable {
    /// The table of `people`.
    #[must_use]
    pub fn of<'a>(people: impl IntoIterator<Item = &'a DrawnPerson>) -> Self {
        let mut counts = [[0usize; 3]; 2];
        let mut totals = [0usize; 2];
        for person in people {
            let class = usize::from(!person.intends);
            totals[class] += 1;
            for (i, cue) in [person.looks, person.smiles, person.waves]
                .into_iter()
                .enumerate()
            {
                counts[class][i] += usize::from(cue);
            }
        }
        #[allow(clippy::cast_precision_loss)] // counts of people
        let share = |class: usize, i: usize| {
            if totals[class] == 0 {
                0.0
            } else {
                counts[class][i] as f64 / totals[class] as f64
            }
        };
        Self {
            intending: totals[0],
            not_intending: totals[1],
            with_intent: [share(0, 0), share(0, 1), share(0, 2)],
            without_intent: [share(1, 0), share(1, 1), share(1, 2)],
        }
    }
}

/// What `generate` wrote.
#[derive(Debug, Clone, Serialize)]
pub struct Generated {
    /// The command's settings.
    pub seed: u64,
    /// Cases.
    pub cases: Vec<GeneratedCase>,
    /// The cues against intent.
    pub cues: CueTable,
}

/// One action line of a scenario file.
struct Action(String);

/// A person being written: their TOML and what the grammar drew.
struct PersonDraft {
    start: (f64, f64, f64),
    actions: Vec<Action>,
    /// `[[person.overlay]]` bodies.
    overlays: Vec<String>,
    intent_from: Option<usize>,
    drawn: DrawnPerson,
}

fn n(value: f64) -> String {
    let rounded = format!("{value:.3}");
    if rounded == "-0.000" {
        "0.000".to_owned()
    } else {
        rounded
    }
}

impl PersonDraft {
    fn new(behaviour: &str, intends: bool, start: (f64, f64, f64)) -> Self {
        Self {
            start,
            actions: Vec::new(),
            overlays: Vec::new(),
            intent_from: None,
            drawn: DrawnPerson {
                behaviour: behaviour.to_owned(),
                intends,
                looks: false,
                smiles: false,
                waves: false,
            },
        }
    }

    fn push(&mut self, line: String) -> usize {
        self.actions.push(Action(line));
        self.actions.len()
    }

    fn walk(&mut self, points: &[(f64, f64)], speed: f64) -> usize {
        let points: Vec<String> = points
            .iter()
            .map(|(x, y)| format!("[{}, {}]", n(*x), n(*y)))
            .collect();
        self.push(format!(
            "walk = {{ to = [{}], speed = {} }}",
            points.join(", "),
            n(speed)
        ))
    }

    /// A walk through `points` that does not stop at the last: the next walk takes over.
    fn walk_through(&mut self, points: &[(f64, f64)], speed: f64) -> usize {
        let index = self.walk(points, speed);
        if let Some(Action(line)) = self.actions.last_mut() {
            // `walk = { to = [...], speed = S }` → `…, speed = S, through = true }`.
            line.truncate(line.len() - " }".len());
            line.push_str(", through = true }");
        }
        index
    }

    fn idle(&mut self, seconds: f64) -> usize {
        self.push(format!("idle = {{ duration = {} }}", n(seconds)))
    }

    fn look_robot(&mut self) -> usize {
        self.drawn.looks = true;
        self.push("look = { at = \"robot\" }".to_owned())
    }

    fn look_at(&mut self, point: [f64; 3]) -> usize {
        self.push(format!(
            "look = {{ at = [{}, {}, {}] }}",
            n(point[0]),
            n(point[1]),
            n(point[2])
        ))
    }

    fn look_ahead(&mut self) -> usize {
        self.push("look = { at = \"ahead\" }".to_owned())
    }

    fn smile(&mut self, rng: &mut impl Rng) -> usize {
        self.drawn.smiles = true;
        let intensity = rng.random_range(0.6..1.0);
        let ramp = rng.random_range(0.3..0.8);
        self.push(format!(
            "expression = {{ name = \"happy\", intensity = {}, ramp = {} }}",
            n(intensity),
            n(ramp)
        ))
    }

    fn wave(&mut self, rng: &mut impl Rng) -> usize {
        self.drawn.waves = true;
        let seconds = rng.random_range(1.0..2.0);
        self.push(format!("wave = {{ duration = {} }}", n(seconds)))
    }

    /// The cues laid over a walk as overlays, each starting once the person comes within
    /// `within` m of the robot: a glance (held 0.8–2 s), a smile, a wave while walking on.
    fn glance_cues(&mut self, cues: &Cues, within: f64, rng: &mut impl Rng) {
        let when = format!("when = {{ within = {} }}", n(within));
        if cues.look {
            self.drawn.looks = true;
            let hold = rng.random_range(0.8..2.0);
            self.overlays
                .push(format!("{when}\nlook = \"robot\"\nhold = {}", n(hold)));
        }
        if cues.smile {
            self.drawn.smiles = true;
            let intensity = rng.random_range(0.6..1.0);
            self.overlays.push(format!(
                "{when}\nexpression = {{ name = \"happy\", intensity = {}, ramp = 0.4 }}",
                n(intensity)
            ));
        }
        if cues.wave {
            self.drawn.waves = true;
            let seconds = rng.random_range(1.0..2.0);
            self.overlays.push(format!("{when}\nwave = {}", n(seconds)));
        }
    }

    fn leave(&mut self, to: (f64, f64), speed: f64) -> usize {
        self.push(format!(
            "leave = {{ to = [{}, {}], speed = {} }}",
            n(to.0),
            n(to.1),
            n(speed)
        ))
    }

    fn toml(&self, rng: &mut impl Rng) -> String {
        let mut text = String::from("\n[[person]]\n");
        let _ = writeln!(
            text,
            "body = {{ gender = {}, age = {}, height = {}, weight = {}, skin = {}, shirt = {}, trousers = {}, hair = {} }}",
            n(rng.random_range(0.0..1.0)),
            n(rng.random_range(0.25..0.75)),
            n(rng.random_range(0.3..0.7)),
            n(rng.random_range(0.3..0.7)),
            rng.random_range(0..6u32),
            rng.random_range(0..8u32),
            rng.random_range(0..6u32),
            rng.random_range(0..5u32),
        );
        let _ = writeln!(
            text,
            "start = {{ x = {}, y = {}, heading = {} }}",
            n(self.start.0),
            n(self.start.1),
            n(self.start.2)
        );
        if let Some(action) = self.intent_from {
            let _ = writeln!(text, "intent_from = {action}");
        }
        for Action(line) in &self.actions {
            let _ = writeln!(text, "[[person.action]]\n{line}");
        }
        for overlay in &self.overlays {
            let _ = writeln!(text, "[[person.overlay]]\n{overlay}");
        }
        text
    }
}

/// The heading from `from` to `to`, degrees.
fn heading(from: (f64, f64), to: (f64, f64)) -> f64 {
    (to.1 - from.1).atan2(to.0 - from.0).to_degrees()
}

fn side(rng: &mut impl Rng) -> f64 {
    if rng.random_bool(0.5) { 1.0 } else { -1.0 }
}

fn speed(rng: &mut impl Rng) -> f64 {
    match rng.random_range(0..3) {
        0 => rng.random_range(0.6..0.9),
        1 => rng.random_range(0.9..1.2),
        _ => rng.random_range(1.2..1.6),
    }
}

/// The cues drawn for one person, the same for every class.
struct Cues {
    look: bool,
    smile: bool,
    wave: bool,
}

fn cues(rng: &mut impl Rng) -> Cues {
    Cues {
        look: rng.random_bool(CUE_LOOK),
        smile: rng.random_bool(CUE_SMILE),
        wave: rng.random_bool(CUE_WAVE),
    }
}

/// The cues a person shows before they move: a look, a smile, a wave.
fn show(person: &mut PersonDraft, cues: &Cues, rng: &mut impl Rng, elsewhere: [f64; 3]) {
    if cues.look {
        person.look_robot();
    } else {
        person.look_at(elsewhere);
    }
    if cues.smile {
        person.smile(rng);
    }
    if cues.wave {
        person.wave(rng);
    }
}

const INTENDING: [&str; 7] = [
    "approach-straight",
    "approach-diagonal",
    "approach-curved",
    "approach-hesitant",
    "approach-late-decision",
    "approach-after-passing",
    "approach-from-a-pair",
];

/// The last two come only with their cue: a wave, a pair.
const NOT_INTENDING: [&str; 9] = [
    "pass-near",
    "pass-far",
    "look-then-leave",
    "toward-then-veer",
    "loiter",
    "stand-close-busy",
    "walk-away",
    "wave-to-someone-else",
    "pair-companion",
];

/// An intending person: the behaviour's path, its decision (the truth's onset) and a stop
/// 0.8–2 m from the robot.
fn intending(behaviour: &str, rng: &mut impl Rng) -> PersonDraft {
    let cue = cues(rng);
    let pace = speed(rng);
    let stop_distance = rng.random_range(0.8..2.0);
    let s = side(rng);
    let stop = (stop_distance, s * rng.random_range(0.0..0.3));
    let shelves = [rng.random_range(4.0..8.0), s * 3.9, 1.3];
    let mut person;
    match behaviour {
        "approach-straight" | "approach-from-a-pair" => {
            let start = (rng.random_range(4.5..6.5), rng.random_range(-0.8..0.8));
            person = PersonDraft::new(behaviour, true, (start.0, start.1, 180.0));
            show(&mut person, &cue, rng, shelves);
            person.intent_from = Some(person.walk(&[stop], pace));
        }
        "approach-diagonal" | "approach-curved" => {
            let start = (rng.random_range(4.0..6.0), s * rng.random_range(2.0..3.2));
            person = PersonDraft::new(behaviour, true, (start.0, start.1, heading(start, stop)));
            show(&mut person, &cue, rng, shelves);
            let path = if behaviour == "approach-curved" {
                // A bend: through a point pulled off the straight line toward the room's middle.
                let mid = (
                    f64::midpoint(start.0, stop.0) + rng.random_range(0.3..1.0),
                    f64::midpoint(start.1, stop.1) - s * rng.random_range(0.4..1.0),
                );
                vec![mid, stop]
            } else {
                vec![stop]
            };
            person.intent_from = Some(person.walk(&path, pace));
        }
        "approach-hesitant" => {
            let start = (rng.random_range(4.5..6.0), s * rng.random_range(2.5..3.4));
            let pause = (rng.random_range(3.0..4.5), s * rng.random_range(0.6..1.4));
            person = PersonDraft::new(behaviour, true, (start.0, start.1, heading(start, pause)));
            person.walk(&[pause], pace);
            person.look_at(shelves);
            person.idle(rng.random_range(0.8..2.0));
            show(&mut person, &cue, rng, [stop.0, stop.1, 1.1]);
            person.intent_from = Some(person.walk(&[stop], pace.min(1.1)));
        }
        _ => {
            // Late decision, or after passing: crosses the room first, then turns to the robot.
            let across = rng.random_range(2.6..4.0);
            let start = (across, s * 3.4);
            let turn_at = if behaviour == "approach-after-passing" {
                (across, -s * rng.random_range(1.4..2.4))
            } else {
                (across, s * rng.random_range(0.3..1.2))
            };
            person = PersonDraft::new(behaviour, true, (start.0, start.1, heading(start, turn_at)));
            person.look_ahead();
            // Walks on into the turn toward the robot: the decision needs no stop.
            let through = person.walk_through(&[turn_at], pace);
            show(&mut person, &cue, rng, [stop.0, stop.1, 1.1]);
            person.walk(&[stop], pace);
            // The decision falls where the walk past turns toward the robot.
            person.intent_from = Some(through + 1);
        }
    }
    person.idle(rng.random_range(2.0..3.0));
    person
}

/// A person who does not intend to interact, showing `cue`.
fn not_intending(
    behaviour: &str,
    rng: &mut impl Rng,
    companion_of: Option<(f64, f64)>,
    cue: &Cues,
) -> PersonDraft {
    let pace = speed(rng);
    let s = side(rng);
    let elsewhere = [rng.random_range(3.0..8.0), -s * 3.9, 1.3];
    let mut person;
    match behaviour {
        "pass-near" | "pass-far" => {
            let x = if behaviour == "pass-near" {
                rng.random_range(1.6..3.0)
            } else {
                rng.random_range(3.0..6.5)
            };
            let (from, to) = ((x, s * 3.5), (x + rng.random_range(-0.5..0.5), -s * 3.5));
            person = PersonDraft::new(behaviour, false, (from.0, from.1, heading(from, to)));
            // Glancing, smiling or waving at the robot while walking on, not stopping.
            person.look_at([x, -s * 4.0, 1.5]);
            person.glance_cues(cue, x + rng.random_range(0.3..1.5), rng);
            person.leave(to, pace);
        }
        "look-then-leave" => {
            let at = (rng.random_range(2.5..4.5), s * rng.random_range(0.8..2.0));
            let from = (at.0 + rng.random_range(0.5..1.5), s * 3.4);
            person = PersonDraft::new(behaviour, false, (from.0, from.1, heading(from, at)));
            person.walk(&[at], pace);
            show(&mut person, cue, rng, elsewhere);
            person.idle(rng.random_range(1.0..2.0));
            person.look_ahead();
            person.leave((at.0 + rng.random_range(0.0..2.0), -s * 3.6), pace);
        }
        "toward-then-veer" => {
            let from = (rng.random_range(5.0..6.5), s * rng.random_range(0.0..1.0));
            let veer = (rng.random_range(2.4..3.5), s * rng.random_range(0.0..0.6));
            person = PersonDraft::new(behaviour, false, (from.0, from.1, heading(from, veer)));
            show(&mut person, cue, rng, elsewhere);
            person.walk_through(&[veer], pace);
            person.look_ahead();
            person.leave((veer.0 + rng.random_range(-0.5..1.0), s * 3.6), pace);
        }
        "loiter" => {
            let at = (rng.random_range(3.0..6.0), s * rng.random_range(0.5..2.5));
            person = PersonDraft::new(
                behaviour,
                false,
                (at.0, at.1, rng.random_range(-180.0..180.0)),
            );
            show(&mut person, cue, rng, elsewhere);
            person.idle(rng.random_range(1.5..3.0));
            let next = (
                at.0 + rng.random_range(-1.0..1.0),
                at.1 + rng.random_range(-0.8..0.8),
            );
            person.walk(&[next], rng.random_range(0.5..0.8));
            person.idle(rng.random_range(3.0..5.0));
        }
        "stand-close-busy" => {
            let at = (rng.random_range(1.3..2.3), s * rng.random_range(0.6..1.5));
            person = PersonDraft::new(behaviour, false, (at.0, at.1, -s * 90.0));
            // Busy: looking down at their hands, or at someone beside them.
            show(&mut person, cue, rng, [at.0 + 0.3, at.1 - s * 0.4, 0.9]);
            person.idle(rng.random_range(6.0..9.0));
        }
        "wave-to-someone-else" => {
            let at = (rng.random_range(2.5..4.5), s * rng.random_range(0.3..1.5));
            person = PersonDraft::new(behaviour, false, (at.0, at.1, 180.0));
            person.look_at([rng.random_range(-1.4..1.0), -s * 3.8, 1.6]);
            person.wave(rng);
            if cue.smile {
                person.smile(rng);
            }
            if cue.look {
                person.idle(rng.random_range(0.5..1.0));
                person.look_robot();
            }
            person.idle(rng.random_range(0.8..1.5));
            person.look_ahead();
            person.leave((at.0 + rng.random_range(0.0..1.5), s * 3.6), pace);
        }
        "pair-companion" => {
            let (x, y) = companion_of.unwrap_or((5.0, 0.0));
            let from = (x + 0.2, y + s * 0.7);
            let to = (rng.random_range(2.5..3.5), s * 3.5);
            person = PersonDraft::new(behaviour, false, (from.0, from.1, heading(from, to)));
            show(&mut person, cue, rng, elsewhere);
            person.leave(to, pace);
        }
        _ => {
            // Walks away from the robot.
            let from = (rng.random_range(1.5..2.5), s * rng.random_range(0.0..1.0));
            let to = (rng.random_range(8.5..9.5), s * rng.random_range(0.0..2.0));
            person = PersonDraft::new("walk-away", false, (from.0, from.1, heading(from, to)));
            show(&mut person, cue, rng, elsewhere);
            person.leave(to, pace);
        }
    }
    person
}

/// One case's scenario file, drawn from `rng`.
fn draw_case(
    name: &str,
    case_seed: u64,
    max_people: usize,
    rng: &mut impl Rng,
) -> (String, Vec<DrawnPerson>) {
    let people = match rng.random_range(0..20) {
        0..=8 => 1,
        9..=14 => 2,
        15..=17 => 3,
        _ => 4,
    }
    .min(max_people.max(1));
    let has_intender = rng.random_bool(0.5);
    let mut drafts = Vec::new();
    if has_intender {
        let behaviour = INTENDING[rng.random_range(0..INTENDING.len())];
        let intender = intending(behaviour, rng);
        let pair_at = (intender.start.0, intender.start.1);
        let pair = behaviour == "approach-from-a-pair" && people >= 2;
        drafts.push(intender);
        if pair {
            let cue = cues(rng);
            drafts.push(not_intending("pair-companion", rng, Some(pair_at), &cue));
        }
    }
    while drafts.len() < people {
        // The cues first, so that a wave to someone else is one of the person's waves: waving
        // stays as frequent without intent as with it.
        let cue = cues(rng);
        let behaviour = if cue.wave && rng.random_bool(0.5) {
            "wave-to-someone-else"
        } else {
            NOT_INTENDING[rng.random_range(0..NOT_INTENDING.len() - 2)]
        };
        drafts.push(not_intending(behaviour, rng, None, &cue));
    }
    let duration = rng.random_range(10.0..13.0);
    let behaviours: Vec<&str> = drafts.iter().map(|d| d.drawn.behaviour.as_str()).collect();
    let mut text = format!(
        "# Generated by `hri-bench generate`: every number fixed; `seed` is the case's.\n\
         name = \"{name}\"\n\
         description = \"generated: {}\"\n\
         seed = {case_seed}\n\
         duration = {}\n",
        behaviours.join(", "),
        n(duration)
    );
    if has_intender {
        text.push_str(
            "\n[criteria]\nonset_window = [-1.0, \"arrival\"]\nresponse_within = \"arrival+0.5\"\n",
        );
    }
    for draft in &drafts {
        text.push_str(&draft.toml(rng));
    }
    text.push_str(&sensing(rng));
    (text, drafts.into_iter().map(|d| d.drawn).collect())
}

/// A generated world's light and camera sensor, drawn last (after the people): a key light
/// from the camera's side of the room, warm to daylight, dimmer or brighter than the bench's
/// one look, and a sensor from clean to grainy.
fn sensing(rng: &mut impl Rng) -> String {
    format!(
        "\n[light]\nazimuth = {}\nelevation = {}\nintensity = {}\ntemperature = {}\nambient = {}\n\
         \n[sensor]\ngain = {}\nread_noise = {}\nshot_noise = {}\n",
        n(rng.random_range(-90.0..30.0)),
        n(rng.random_range(35.0..75.0)),
        n(rng.random_range(0.6..1.3)),
        n(rng.random_range(3_000.0..6_500.0)),
        n(rng.random_range(0.7..1.2)),
        n(rng.random_range(0.8..1.25)),
        n(rng.random_range(0.0..3.0)),
        n(rng.random_range(0.0..0.4)),
    )
}

/// Samples `options.count` cases, binds each (drawing again when one cannot judge a
/// detector), writes each as `<out>/gen-<seed>-<i>.toml` and `<out>/generated.json` (every
/// case's people and cues, and the cue table). `on_case` is called after each case.
pub fn generate(
    options: &GenerateOptions,
    assets: &HumanAssets,
    mut on_case: impl FnMut(&GeneratedCase),
) -> Result<Generated> {
    if options.count == 0 {
        return Err(Error::invalid("--count 0", "expected at least 1 case"));
    }
    if !(1..=4).contains(&options.max_people) {
        return Err(Error::invalid(
            format!("--max-people {}", options.max_people),
            "expected 1 to 4",
        ));
    }
    if let Some(faults) = &options.faults {
        crate::running::faults::FaultSpec::parse(faults)?;
    }
    crate::error::create_dir(&options.out)?;
    let mut cases = Vec::with_capacity(options.count);
    for index in 0..options.count {
        let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
        rng.set_stream(index as u64);
        let name = format!("gen-{}-{index:04}", options.seed);
        let file = options.out.join(format!("{name}.toml"));
        let mut rejected = 0;
        let mut kept = None;
        for _ in 0..ATTEMPTS {
            let case_seed: u64 = rng.random();
            let (mut text, people) = draw_case(&name, case_seed, options.max_people, &mut rng);
            if let Some(faults) = &options.faults {
                let seed_line = format!("seed = {case_seed}\n");
                text = text.replacen(
                    &seed_line,
                    &format!("{seed_line}faults = \"{faults}\"\n"),
                    1,
                );
            }
            crate::error::write(&file, text.as_bytes())?;
            let loaded = load_cases(&file, None, 0)?;
            let mut problems = Vec::new();
            for case in &loaded {
                problems.extend(binding_problems(
                    case,
                    assets,
                    DetectorConfig::default(),
                    Strictness::Suite,
                )?);
            }
            if problems.is_empty() {
                kept = Some((case_seed, people));
                break;
            }
            log::debug!("{name}: drawn again: {}", problems.join("; "));
            rejected += 1;
        }
        let Some((seed, people)) = kept else {
            return Err(Error::invalid(
                name,
                format!("no draw of {ATTEMPTS} could judge a detector (the grammar is broken)"),
            ));
        };
        let case = GeneratedCase {
            file,
            seed,
            people,
            rejected,
        };
        on_case(&case);
        cases.push(case);
    }
    let cues = CueTable::of(cases.iter().flat_map(|c| &c.people));
    let generated = Generated {
        seed: options.seed,
        cases,
        cues,
    };
    let manifest = options.out.join("generated.json");
    let json = serde_json::to_vec_pretty(&generated)
        .map_err(|e| Error::bad_file(&manifest, e.to_string()))?;
    crate::error::write(&manifest, &json)?;
    Ok(generated)
}

/// The people of `count` cases drawn without binding: what the grammar alone gives, for
/// measuring it (the cue table over many draws).
#[must_use]
pub fn sample_people(seed: u64, count: usize, max_people: usize) -> Vec<DrawnPerson> {
    let mut people = Vec::new();
    for index in 0..count {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(index as u64);
        let (_, drawn) = draw_case("sample", 0, max_people, &mut rng);
        people.extend(drawn);
    }
    people
}

/// A source of randomness fed by a point of the unit cube: each call takes the next coordinate
/// (a `u64` draw is `u · 2⁶⁴`), so every draw of the grammar is a monotone function of one
/// coordinate, in the grammar's order; past the last coordinate, a seeded stream.
struct PointRng<'a> {
    point: &'a [f64],
    next: usize,
    rest: ChaCha8Rng,
}

impl rand::RngCore for PointRng<'_> {
    fn next_u32(&mut self) -> u32 {
        (self.next_u64() >> 32) as u32
    }

    fn next_u64(&mut self) -> u64 {
        match self.point.get(self.next) {
            Some(u) => {
                self.next += 1;
                // The float-to-int cast saturates: u = 1 gives u64::MAX.
                (u.clamp(0.0, 1.0) * 18_446_744_073_709_551_616.0) as u64
            }
            None => self.rest.next_u64(),
        }
    }

    fn fill_bytes(&mut self, bytes: &mut [u8]) {
        for chunk in bytes.chunks_mut(8) {
            let value = self.next_u64().to_le_bytes();
            chunk.copy_from_slice(&value[..chunk.len()]);
        }
    }
}

/// One case's scenario file drawn from the grammar with `point`'s coordinates as its draws
/// (what `search` samples over a generator target); `header` comment lines go on top.
#[must_use]
pub fn case_at_point(
    point: &[f64],
    name: &str,
    case_seed: u64,
    max_people: usize,
    header: &str,
) -> String {
    let mut rng = PointRng {
        point,
        next: 0,
        rest: ChaCha8Rng::seed_from_u64(case_seed),
    };
    let (text, _) = draw_case(name, case_seed, max_people, &mut rng);
    let mut out: String = header.lines().map(|l| format!("# {l}\n")).collect();
    out.push_str(&text);
    out
}

/// Whether `path` is a generated scenario (its first line says so).
#[must_use]
pub fn is_generated(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .is_ok_and(|text| text.starts_with("# Generated by `hri-bench generate`"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Looking at the robot, smiling and waving come as often without intent as with it: over
    /// 3 000 drawn cases each share differs by less than 0.04 between the classes.
    #[test]
    fn cues_say_nothing_of_intent() {
        let table = CueTable::of(&sample_people(7, 3000, 4));
        assert!(
            table.intending > 1000 && table.not_intending > 1000,
            "{table:?}"
        );
        for (i, expected) in [CUE_LOOK, CUE_SMILE, CUE_WAVE].into_iter().enumerate() {
            let (with, without) = (table.with_intent[i], table.without_intent[i]);
            assert!((with - without).abs() < 0.04, "cue {i}: {table:?}");
            assert!((with - expected).abs() < 0.04, "cue {i}: {table:?}");
        }
    }

    #[test]
    fn every_behaviour_is_drawn() {
        let people = sample_people(3, 800, 4);
        for behaviour in INTENDING.iter().chain(&NOT_INTENDING) {
            assert!(
                people.iter().any(|p| p.behaviour == *behaviour),
                "{behaviour} never drawn"
            );
        }
        assert!(
            people
                .iter()
                .filter(|p| p.intends)
                .all(|p| INTENDING.contains(&p.behaviour.as_str()))
        );
    }

    #[test]
    fn a_draw_is_a_valid_scenario_with_fixed_numbers() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (text, people) = draw_case("gen-x", 5, 4, &mut rng);
        assert!(!people.is_empty());
        assert!(
            !text.contains("uniform") && !text.contains("normal"),
            "{text}"
        );
        let dir = std::env::temp_dir().join(format!("hri-generate-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let file = dir.join("gen-x.toml");
        std::fs::write(&file, &text).unwrap_or_else(|e| panic!("{e}"));
        let cases = load_cases(&file, None, 0).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(cases.len(), 1);
        // Each world is lit and sensed in its own way.
        assert!(
            cases[0].light.is_some() && cases[0].sensor.is_some(),
            "{text}"
        );
        assert_eq!(cases[0].people.len(), people.len());
        assert!(is_generated(&file));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
