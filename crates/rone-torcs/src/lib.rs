//! The rone robot module for TORCS 1.3.7: a shared library that TORCS loads as the
//! driver `rone` (`drivers/rone/rone.so`), exporting `rone(tModInfo *)`.
//!
//! It offers two drivers, both in `car2-trb1`:
//! - index 0 drives with a rone controller: every robot step (about 21 ms of simulated
//!   time) it computes the controller's 12 inputs, steps the network, applies its
//!   steering and accelerate/brake outputs and the paper's gear rule ([`drive`]);
//! - index 1 is TORCS's stock Inferno robot (its driver 4, loaded from Inferno's own
//!   library with its own car setup), to which every callback is passed on; with the
//!   paper's gear rule asked for, the module sets Inferno's forward gears after
//!   Inferno drives (Inferno still engages neutral and reverse itself to turn round).
//!
//! Either way the module measures the episode (distance raced, off-track physics steps,
//! a tailspin), ends it after the requested physics steps by marking the car finished,
//! and writes one [`EpisodeRecord`] as JSON. The episode is described by the JSON file
//! named in `RONE_TORCS_EPISODE` ([`EpisodeSpec`]); with a trace asked for, it also
//! writes a CSV file: the header `kind,a,b,c,d,e`, then one `edge,x_left,y_left,
//! x_right,y_right,` row per track piece (its start corners, in m), then one
//! `car,time,x,y,speed,distance` row per robot step (s, m, m, km/h, m raced).
//!
//! A controller's car setup is Inferno's (`drivers/inferno/4/default.xml`, with the
//! fuel Inferno would load for the race) or the car's default, as the episode says.
//! TORCS's own functions (reading setup files) are found in the running TORCS
//! process when needed, so the library has no link-time dependency on TORCS.
//!
//! Licence: GPL-2.0-or-later, as TORCS, into which it is loaded.

pub mod drive;
pub mod layout;

use drive::{Observation, Sensed, Shape, Tally, Turn, commands, gear, inputs};
use layout::*;
use rone::net::Controller;
use rone::problems::car_racing::{
    CarSetup, Driver, EPISODE_FORMAT, EPISODE_VARIABLE, Ending, EpisodeRecord, EpisodeSpec, Gears,
    PHYSICS_STEP, race_laps,
};
use rone::search::Genotype;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::io::Write;
use std::sync::Mutex;

/// Inferno's driver for `car2-trb1`.
const INFERNO_INDEX: c_int = 4;
/// Inferno's fuel use per metre (its `MyCar::MAX_FUEL_PER_METER`), l/m.
const INFERNO_FUEL_PER_METRE: f64 = 0.0008;
/// A lap longer than this plus a tenth of a second per metre of the track gets a car
/// eliminated (TORCS 1.3.7's race engine).
const LAP_TIME_ALLOWANCE: f64 = 84.5;

/// One episode in progress.
struct Episode {
    spec: EpisodeSpec,
    controller: Option<Box<dyn Controller>>,
    inferno: Option<RobotItf>,
    tally: Tally,
    track_length: f64,
    laps: i64,
    damage: f64,
    lap_time: f64,
    trace: Option<std::io::BufWriter<std::fs::File>>,
    traced_track: bool,
    written: bool,
}

// SAFETY: TORCS calls robots from its one simulation thread, so the episode (its
// controller and Inferno's callbacks) is only ever used there; the mutex only makes it
// a static.
unsafe impl Send for Episode {}

static EPISODE: Mutex<Option<Episode>> = Mutex::new(None);

/// A TORCS function, looked up by its (C++) symbol in the running process.
fn torcs_function(symbol: &CStr) -> Option<*mut c_void> {
    // SAFETY: dlsym with RTLD_DEFAULT only reads the process's symbol tables.
    let f = unsafe { libc::dlsym(libc::RTLD_DEFAULT, symbol.as_ptr()) };
    (!f.is_null()).then_some(f)
}

/// The episode's description from `RONE_TORCS_EPISODE`.
fn read_spec() -> Result<EpisodeSpec, String> {
    let path = std::env::var_os(EPISODE_VARIABLE)
        .ok_or_else(|| format!("{EPISODE_VARIABLE} is not set"))?;
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("{}: cannot read: {e}", path.to_string_lossy()))?;
    let spec: EpisodeSpec = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not an episode: {e}", path.to_string_lossy()))?;
    if spec.format != EPISODE_FORMAT {
        return Err(format!("the episode's format is {:?}", spec.format));
    }
    Ok(spec)
}

/// The controller of the episode, built once for the process's one episode (its
/// genotype lives as long as the process).
fn build_controller(spec: &EpisodeSpec) -> Result<Box<dyn Controller>, String> {
    let body = spec
        .controller
        .as_ref()
        .ok_or("the episode names no controller")?;
    body.check().map_err(|e| e.to_string())?;
    let encoding = body.encoding();
    if (encoding.inputs(), encoding.outputs()) != (12, 2) {
        return Err(format!(
            "the controller has {} inputs and {} outputs; the car needs 12 and 2",
            encoding.inputs(),
            encoding.outputs()
        ));
    }
    let genotype: &'static Genotype = Box::leak(Box::new(body.genotype()));
    let encoding: &'static _ = Box::leak(Box::new(encoding));
    Ok(encoding.controller(genotype))
}

/// Inferno's callbacks for its driver 4, from its own library.
fn load_inferno(spec: &EpisodeSpec) -> Result<RobotItf, String> {
    let path = spec.torcs_libdir.join("drivers/inferno/inferno.so");
    let c_path = CString::new(path.to_string_lossy().as_bytes()).map_err(|e| e.to_string())?;
    // SAFETY: dlopen of TORCS's own robot library, as TORCS itself loads it.
    let library = unsafe { libc::dlopen(c_path.as_ptr(), libc::RTLD_NOW) };
    if library.is_null() {
        return Err(format!("cannot load {}", path.display()));
    }
    // SAFETY: `inferno` is the library's module entry point, `int inferno(tModInfo *)`.
    let entry = unsafe { libc::dlsym(library, c"inferno".as_ptr()) };
    if entry.is_null() {
        return Err(format!("{} has no entry point `inferno`", path.display()));
    }
    // SAFETY: the entry point's type is TORCS's tfModInfo.
    let entry: unsafe extern "C" fn(*mut ModInfo) -> c_int = unsafe { std::mem::transmute(entry) };
    let mut infos = [ModInfo {
        name: std::ptr::null(),
        desc: std::ptr::null(),
        init: None,
        gf_id: 0,
        index: 0,
        prio: 0,
        magic: 0,
    }; 10];
    // SAFETY: Inferno fills its 10 entries, as TORCS's loader expects.
    unsafe { entry(infos.as_mut_ptr()) };
    let init = infos
        .iter()
        .find(|i| i.index == INFERNO_INDEX)
        .and_then(|i| i.init)
        .ok_or("Inferno offers no driver 4")?;
    let mut itf = RobotItf::default();
    // SAFETY: the init function fills a tRobotItf.
    unsafe { init(INFERNO_INDEX, (&raw mut itf).cast()) };
    Ok(itf)
}

/// Runs `body` on the episode, reporting a failure or a panic on TORCS's output (the
/// episode then has no record, which rone reports).
fn with_episode(what: &str, body: impl FnOnce(&mut Option<Episode>) -> Result<(), String>) {
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut guard = EPISODE.lock().unwrap_or_else(|e| e.into_inner());
        body(&mut guard)
    }));
    match outcome {
        Ok(Ok(())) => {}
        Ok(Err(message)) => eprintln!("rone module, {what}: {message}"),
        Err(_) => eprintln!("rone module, {what}: panicked"),
    }
}

/// The module's entry point: the two drivers it offers.
///
/// # Safety
/// `modinfo` points to TORCS's array of at least 10 entries.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rone(modinfo: *mut ModInfo) -> c_int {
    let drivers: [(&CStr, &CStr); 2] = [
        (c"rone", c"a rone controller in car2-trb1"),
        (c"rone inferno", c"Inferno (driver 4) measured by rone"),
    ];
    for (index, (name, desc)) in drivers.iter().enumerate() {
        // SAFETY: TORCS's array has room for 10 entries; it frees the names with free(),
        // so they are malloc'd copies.
        unsafe {
            *modinfo.add(index) = ModInfo {
                name: libc::strdup(name.as_ptr()),
                desc: libc::strdup(desc.as_ptr()),
                init: Some(init),
                gf_id: ROBOT_INTERFACE,
                index: index as c_int,
                prio: 0,
                magic: 0,
            };
        }
    }
    0
}

/// Fills the callbacks of driver `index`.
unsafe extern "C" fn init(index: c_int, pt: *mut c_void) -> c_int {
    let itf = RobotItf {
        new_track: Some(new_track),
        new_race: Some(new_race),
        end_race: Some(end_race),
        drive: Some(drive_car),
        pit_command: Some(pit_command),
        shutdown: Some(shutdown),
        index,
    };
    // SAFETY: TORCS passes a tRobotItf to fill.
    unsafe { pt.cast::<RobotItf>().write(itf) };
    0
}

/// Reads the episode, prepares its driver and sets the car's setup.
unsafe extern "C" fn new_track(
    index: c_int,
    track: *mut c_void,
    car_handle: *mut c_void,
    car_parm_handle: *mut *mut c_void,
    situation: *mut c_void,
) {
    with_episode("new track", |episode| {
        let spec = read_spec()?;
        let expected = match spec.driver {
            Driver::Controller => 0,
            Driver::Inferno => 1,
        };
        if index != expected {
            return Err(format!(
                "driver {index} raced, but the episode is for {expected}"
            ));
        }
        // SAFETY: TORCS passes its loaded track.
        let track_length = f64::from(unsafe { read::<f32>(track, TRACK_LENGTH) });
        let mut inferno = None;
        let mut controller = None;
        match spec.driver {
            Driver::Inferno => {
                let itf = load_inferno(&spec)?;
                if let Some(f) = itf.new_track {
                    // SAFETY: Inferno's own callback with TORCS's arguments.
                    unsafe { f(INFERNO_INDEX, track, car_handle, car_parm_handle, situation) };
                }
                inferno = Some(itf);
                if spec.setup == CarSetup::Default {
                    // SAFETY: TORCS passes where the car's setup handle goes.
                    unsafe { *car_parm_handle = std::ptr::null_mut() };
                }
            }
            Driver::Controller => {
                controller = Some(build_controller(&spec)?);
                let handle = match spec.setup {
                    CarSetup::Default => std::ptr::null_mut(),
                    CarSetup::Inferno => inferno_setup(track_length, spec.steps)?,
                };
                // SAFETY: TORCS passes where the car's setup handle goes.
                unsafe { *car_parm_handle = handle };
            }
        }
        if let Some(litres) = spec.fuel {
            // SAFETY: TORCS passes where the car's setup handle goes, set above.
            let handle = unsafe { *car_parm_handle };
            if handle.is_null() {
                return Err("a fuel load needs a setup to hold it (setup = inferno)".into());
            }
            set_fuel(handle, litres)?;
        }
        let trace = match &spec.trace {
            Some(path) => Some(std::io::BufWriter::new(
                std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?,
            )),
            None => None,
        };
        *episode = Some(Episode {
            spec,
            controller,
            inferno,
            tally: Tally::default(),
            track_length,
            laps: 0,
            damage: 0.0,
            lap_time: 0.0,
            trace,
            traced_track: false,
            written: false,
        });
        Ok(())
    });
}

/// Inferno's setup for `car2-trb1` with the fuel Inferno loads for the race.
fn inferno_setup(track_length: f64, steps: u64) -> Result<*mut c_void, String> {
    let read = torcs_function(c"_Z14GfParmReadFilePKci").ok_or("TORCS has no GfParmReadFile")?;
    type ReadFile = unsafe extern "C" fn(*const c_char, c_int) -> *mut c_void;
    // SAFETY: the function's signature in TORCS 1.3.7's tgf.h.
    let read = unsafe { std::mem::transmute::<*mut c_void, ReadFile>(read) };
    // SAFETY: a path relative to TORCS's data folder, TORCS's working folder.
    let handle = unsafe { read(c"drivers/inferno/4/default.xml".as_ptr(), 1) };
    if handle.is_null() {
        return Err("cannot read drivers/inferno/4/default.xml".into());
    }
    let laps = race_laps(steps) as f64;
    set_fuel(
        handle,
        (track_length * INFERNO_FUEL_PER_METRE * (laps + 1.0)).min(100.0),
    )?;
    Ok(handle)
}

/// Sets the initial fuel, in litres, of the setup `handle`.
fn set_fuel(handle: *mut c_void, litres: f64) -> Result<(), String> {
    let set = torcs_function(c"_Z12GfParmSetNumPvPKcS1_S1_f").ok_or("TORCS has no GfParmSetNum")?;
    type SetNum = unsafe extern "C" fn(
        *mut c_void,
        *const c_char,
        *const c_char,
        *const c_char,
        f32,
    ) -> c_int;
    // SAFETY: the function's signature in TORCS 1.3.7's tgf.h.
    let set = unsafe { std::mem::transmute::<*mut c_void, SetNum>(set) };
    // SAFETY: a live handle; section and key as Inferno sets them.
    unsafe {
        set(
            handle,
            c"Car".as_ptr(),
            c"initial fuel".as_ptr(),
            std::ptr::null(),
            litres as f32,
        )
    };
    Ok(())
}

/// Passes the race's start on to Inferno.
unsafe extern "C" fn new_race(_index: c_int, car: *mut c_void, situation: *mut c_void) {
    with_episode("new race", |episode| {
        let episode = episode.as_mut().ok_or("no episode")?;
        if let Some(f) = episode.inferno.and_then(|i| i.new_race) {
            // SAFETY: Inferno's own callback with TORCS's arguments.
            unsafe { f(INFERNO_INDEX, car, situation) };
        }
        Ok(())
    });
}

/// The track piece's shape.
///
/// # Safety
/// `segment` is a live tTrackSeg.
unsafe fn shape(segment: *const c_void) -> Shape {
    // SAFETY: the caller's segment.
    let (kind, radius) = unsafe {
        (
            read::<c_int>(segment, SEGMENT_TYPE),
            read::<f32>(segment, SEGMENT_RADIUS),
        )
    };
    let turn = match kind {
        TURN_RIGHT => Turn::Right,
        TURN_LEFT => Turn::Left,
        _ => Turn::Straight,
    };
    Shape {
        turn,
        radius: f64::from(radius),
    }
}

/// What the car senses, from the car.
///
/// # Safety
/// `car` is TORCS's live tCarElt.
unsafe fn sense(car: *const c_void) -> Sensed {
    // SAFETY: the fields of a live car and its current track piece.
    unsafe {
        let position = car.cast::<u8>().add(CAR_TRACK_POSITION).cast::<c_void>();
        let segment: *const c_void = read(position, POSITION_SEGMENT);
        let current = shape(segment);
        let mut next = current;
        let mut ahead: *const c_void = read(segment, SEGMENT_NEXT);
        // The first piece ahead of another shape (a loop of one shape ends the search).
        while ahead != segment {
            next = shape(ahead);
            if next != current {
                break;
            }
            ahead = read(ahead, SEGMENT_NEXT);
        }
        let heading = f64::from(read::<f32>(segment, SEGMENT_ANGLE));
        let to_start = f64::from(read::<f32>(position, POSITION_TO_START));
        let track_heading = match current.turn {
            Turn::Straight => heading,
            Turn::Right => heading - to_start,
            Turn::Left => heading + to_start,
        };
        Sensed {
            to_left: f64::from(read::<f32>(position, POSITION_TO_LEFT)),
            to_right: f64::from(read::<f32>(position, POSITION_TO_RIGHT)),
            width: f64::from(read::<f32>(segment, SEGMENT_WIDTH)),
            angle: track_heading - f64::from(read::<f32>(car, CAR_YAW)),
            speed: f64::from(read::<f32>(car, CAR_SPEED_X)),
            current,
            next,
        }
    }
}

/// Writes the track's edges into the trace: each piece's start corners.
///
/// # Safety
/// `car` is TORCS's live tCarElt.
unsafe fn trace_track(trace: &mut impl Write, car: *const c_void) -> std::io::Result<()> {
    writeln!(trace, "kind,a,b,c,d,e")?;
    // SAFETY: the pieces of the live track, a ring from the car's.
    unsafe {
        let position = car.cast::<u8>().add(CAR_TRACK_POSITION).cast::<c_void>();
        let first: *const c_void = read(position, POSITION_SEGMENT);
        let mut piece = first;
        loop {
            let corner = |k: usize| -> (f32, f32) {
                let base = SEGMENT_VERTEX + k * 12;
                (read(piece, base), read(piece, base + 4))
            };
            let ((lx, ly), (rx, ry)) = (corner(0), corner(1));
            writeln!(trace, "edge,{lx},{ly},{rx},{ry},")?;
            piece = read(piece, SEGMENT_NEXT);
            if piece == first {
                break;
            }
        }
    }
    Ok(())
}

/// One robot step: drive (or let Inferno drive), measure, and end the episode when
/// its steps are done.
unsafe extern "C" fn drive_car(_index: c_int, car: *mut c_void, situation: *mut c_void) {
    with_episode("drive", |episode| {
        let episode = episode.as_mut().ok_or("no episode")?;
        if episode.written {
            return Ok(());
        }
        // SAFETY: TORCS's live situation and car, for the rest of this function.
        let time: f64 = unsafe { read(situation, SITUATION_TIME) };
        let sensed = unsafe { sense(car) };
        match (&mut episode.controller, episode.inferno) {
            (Some(controller), _) => {
                let c = commands(controller.step(&inputs(&sensed)));
                unsafe {
                    write(car, CTRL_STEER, c.steer as f32);
                    write(car, CTRL_ACCEL, c.accel as f32);
                    write(car, CTRL_BRAKE, c.brake as f32);
                    write(car, CTRL_CLUTCH, 0.0f32);
                }
            }
            (None, Some(itf)) => {
                if let Some(f) = itf.drive {
                    // SAFETY: Inferno's own callback with TORCS's arguments.
                    unsafe { f(INFERNO_INDEX, car, situation) };
                }
            }
            (None, None) => return Err("the episode has no driver".into()),
        }
        // The paper's gear rule for every forward gear; Inferno still engages neutral
        // and reverse itself to turn round when it believes it is stuck (it does at
        // some standing starts), which the rule would otherwise forbid for ever.
        let wants: c_int = unsafe { read(car, CTRL_GEAR) };
        let inferno_reversing = episode.inferno.is_some() && wants <= 0;
        let paper = episode.controller.is_some() || episode.spec.gears == Gears::Paper;
        if paper && !inferno_reversing {
            let current: c_int = unsafe { read(car, CAR_GEAR) };
            unsafe { write(car, CTRL_GEAR, gear(current, sensed.speed * 3.6)) };
        }
        if time < 0.0 {
            // The countdown: the car cannot move yet.
            return Ok(());
        }
        let steps = (time / PHYSICS_STEP).round() as u64;
        let velocity: (f32, f32) = unsafe { (read(car, CAR_SPEED_X), read(car, CAR_SPEED_Y)) };
        episode.tally.observe(Observation {
            steps,
            distance_raced: f64::from(unsafe { read::<f32>(car, CAR_DISTANCE_RACED) }),
            off_track: sensed.to_left < 0.0 || sensed.to_right < 0.0,
            velocity: (f64::from(velocity.0), f64::from(velocity.1)),
        });
        episode.laps = i64::from(unsafe { read::<c_int>(car, CAR_LAPS) });
        episode.damage = f64::from(unsafe { read::<c_int>(car, CAR_DAMAGE) });
        episode.lap_time = unsafe { read(car, CAR_LAP_TIME) };
        if let Some(trace) = &mut episode.trace {
            let io = |e: std::io::Error| format!("the trace: {e}");
            if !episode.traced_track {
                unsafe { trace_track(trace, car) }.map_err(io)?;
                episode.traced_track = true;
            }
            let (x, y): (f32, f32) = unsafe { (read(car, CAR_POS_X), read(car, CAR_POS_Y)) };
            let (speed, distance) = (sensed.speed * 3.6, episode.tally.distance);
            writeln!(trace, "car,{time},{x},{y},{speed},{distance}").map_err(io)?;
        }
        if steps >= episode.spec.steps {
            let state: c_int = unsafe { read(car, CAR_STATE) };
            unsafe { write(car, CAR_STATE, state | STATE_FINISH) };
            finish(episode, Ending::Time)?;
        }
        Ok(())
    });
}

/// Writes the episode's record, once.
fn finish(episode: &mut Episode, ending: Ending) -> Result<(), String> {
    if episode.written {
        return Ok(());
    }
    episode.written = true;
    if let Some(trace) = &mut episode.trace {
        trace.flush().map_err(|e| format!("the trace: {e}"))?;
    }
    let t = &episode.tally;
    let record = EpisodeRecord {
        start: episode.spec.start,
        distance: t.distance,
        off_track_steps: t.off_track_steps,
        steps: t.steps,
        tailspin: t.tailspin,
        ending,
        damage: episode.damage,
        laps: episode.laps,
        top_speed: t.top_speed,
        track_length: episode.track_length,
    };
    let text = serde_json::to_string(&record).map_err(|e| e.to_string())?;
    std::fs::write(&episode.spec.result, text)
        .map_err(|e| format!("{}: {e}", episode.spec.result.display()))
}

/// The record of an episode the race ended before its steps were done.
fn finish_early(episode: &mut Episode) -> Result<(), String> {
    let ending = if episode.damage > f64::from(episode.spec.max_damage) {
        Ending::Damage
    } else if episode.lap_time >= LAP_TIME_ALLOWANCE + episode.track_length / 10.0 - 0.1 {
        Ending::LapTime
    } else {
        Ending::RaceEnded
    };
    finish(episode, ending)
}

/// The race ended: passes it on to Inferno, and records an early end.
unsafe extern "C" fn end_race(_index: c_int, car: *mut c_void, situation: *mut c_void) {
    with_episode("end race", |episode| {
        let episode = episode.as_mut().ok_or("no episode")?;
        if let Some(f) = episode.inferno.and_then(|i| i.end_race) {
            // SAFETY: Inferno's own callback with TORCS's arguments.
            unsafe { f(INFERNO_INDEX, car, situation) };
        }
        finish_early(episode)
    });
}

/// Pit stops: passed on to Inferno; a controller never stops.
unsafe extern "C" fn pit_command(_index: c_int, car: *mut c_void, situation: *mut c_void) -> c_int {
    let mut answer = 0;
    with_episode("pit command", |episode| {
        let episode = episode.as_mut().ok_or("no episode")?;
        if let Some(f) = episode.inferno.and_then(|i| i.pit_command) {
            // SAFETY: Inferno's own callback with TORCS's arguments.
            answer = unsafe { f(INFERNO_INDEX, car, situation) };
        }
        Ok(())
    });
    answer
}

/// The module is released: Inferno too, and an episode without a record gets one.
unsafe extern "C" fn shutdown(_index: c_int) {
    with_episode("shutdown", |episode| {
        if let Some(episode) = episode.as_mut() {
            if let Some(f) = episode.inferno.and_then(|i| i.shutdown) {
                // SAFETY: Inferno's own callback.
                unsafe { f(INFERNO_INDEX) };
            }
            finish_early(episode)?;
        }
        *episode = None;
        Ok(())
    });
}
