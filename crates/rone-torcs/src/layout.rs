//! TORCS 1.3.7's structures as the module reads and writes them: byte offsets measured
//! with `offsetof` against the 1.3.7 headers on x86-64 (`offsets.cpp`, checked by
//! `tests/it/layout.rs` wherever the headers are), and the two interface structures the
//! module fills, `tModInfo` and `tRobotItf`, as `#[repr(C)]` structs.
//!
//! TORCS 1.3.7 is frozen, so these never change; a TORCS of another version needs its
//! own measurement.

use std::os::raw::{c_char, c_int, c_uint, c_void};

/// sizeof(tCarElt).
pub const SIZEOF_CAR: usize = 2672;
/// tCarElt `_steerLock` (f32, rad).
pub const CAR_STEER_LOCK: usize = 200;
/// tCarElt `_pos_X` (f32, m, the world frame).
pub const CAR_POS_X: usize = 328;
/// tCarElt `_pos_Y` (f32, m).
pub const CAR_POS_Y: usize = 332;
/// tCarElt `_yaw` (f32, rad).
pub const CAR_YAW: usize = 348;
/// tCarElt `_speed_x` (f32, m/s, forward in the car's frame).
pub const CAR_SPEED_X: usize = 352;
/// tCarElt `_speed_y` (f32, m/s, leftward in the car's frame).
pub const CAR_SPEED_Y: usize = 356;
/// tCarElt `_trkPos` (tTrkLocPos).
pub const CAR_TRACK_POSITION: usize = 544;
/// tCarElt `_state` (int).
pub const CAR_STATE: usize = 576;
/// tCarElt `_curLapTime` (double, s).
pub const CAR_LAP_TIME: usize = 704;
/// tCarElt `_laps` (int).
pub const CAR_LAPS: usize = 736;
/// tCarElt `_distRaced` (f32, m).
pub const CAR_DISTANCE_RACED: usize = 784;
/// tCarElt `_gear` (int).
pub const CAR_GEAR: usize = 1344;
/// tCarElt `_dammage` (int).
pub const CAR_DAMAGE: usize = 1496;
/// tCarElt `ctrl.steer` (f32, −1…1, positive to the left).
pub const CTRL_STEER: usize = 1536;
/// tCarElt `ctrl.accelCmd` (f32, 0…1).
pub const CTRL_ACCEL: usize = 1540;
/// tCarElt `ctrl.brakeCmd` (f32, 0…1).
pub const CTRL_BRAKE: usize = 1544;
/// tCarElt `ctrl.clutchCmd` (f32, 0…1).
pub const CTRL_CLUTCH: usize = 1548;
/// tCarElt `ctrl.gear` (int).
pub const CTRL_GEAR: usize = 1552;
/// tTrkLocPos `seg` (pointer to tTrackSeg).
pub const POSITION_SEGMENT: usize = 0;
/// tTrkLocPos `toStart` (f32: m on a straight, rad on a turn).
pub const POSITION_TO_START: usize = 12;
/// tTrkLocPos `toRight` (f32, m; negative beyond the right edge).
pub const POSITION_TO_RIGHT: usize = 16;
/// tTrkLocPos `toMiddle` (f32, m; positive to the left).
pub const POSITION_TO_MIDDLE: usize = 20;
/// tTrkLocPos `toLeft` (f32, m; negative beyond the left edge).
pub const POSITION_TO_LEFT: usize = 24;
/// tTrackSeg `id` (int).
pub const SEGMENT_ID: usize = 8;
/// tTrackSeg `type` (int: 1 right, 2 left, 3 straight).
pub const SEGMENT_TYPE: usize = 12;
/// tTrackSeg `length` (f32, m).
pub const SEGMENT_LENGTH: usize = 24;
/// tTrackSeg `width` (f32, m).
pub const SEGMENT_WIDTH: usize = 28;
/// tTrackSeg `radius` (f32, m; 0 on straights).
pub const SEGMENT_RADIUS: usize = 44;
/// tTrackSeg `vertex` (4 × t3Dd of 3 f32: start-left, start-right, end-left, end-right).
pub const SEGMENT_VERTEX: usize = 72;
/// tTrackSeg `angle` (7 f32; `angle[0]`, TR_ZS, is the heading at its start).
pub const SEGMENT_ANGLE: usize = 120;
/// tTrackSeg `next` (pointer).
pub const SEGMENT_NEXT: usize = 232;
/// tTrack `nseg` (int).
pub const TRACK_SEGMENTS: usize = 48;
/// tTrack `length` (f32, m).
pub const TRACK_LENGTH: usize = 56;
/// tSituation `currentTime` (double, s since the start; negative in the countdown).
pub const SITUATION_TIME: usize = 40;
/// TR_RGT.
pub const TURN_RIGHT: i32 = 1;
/// TR_LFT.
pub const TURN_LEFT: i32 = 2;
/// ROB_IDENT: the robot interface version the module implements.
pub const ROBOT_INTERFACE: u32 = 0;
/// RM_CAR_STATE_FINISH: the module sets it to end the episode.
pub const STATE_FINISH: i32 = 0x100;

/// Every measured value by its name in `offsets.cpp`'s output.
pub const LAYOUT: [(&str, usize); 41] = [
    ("sizeof_tModInfo", std::mem::size_of::<ModInfo>()),
    ("sizeof_tRobotItf", std::mem::size_of::<RobotItf>()),
    ("sizeof_tCarElt", SIZEOF_CAR),
    ("car_steerLock", CAR_STEER_LOCK),
    ("car_pos_X", CAR_POS_X),
    ("car_pos_Y", CAR_POS_Y),
    ("car_yaw", CAR_YAW),
    ("car_speed_x", CAR_SPEED_X),
    ("car_speed_y", CAR_SPEED_Y),
    ("car_trkPos", CAR_TRACK_POSITION),
    ("car_state", CAR_STATE),
    ("car_curLapTime", CAR_LAP_TIME),
    ("car_laps", CAR_LAPS),
    ("car_distRaced", CAR_DISTANCE_RACED),
    ("car_gear", CAR_GEAR),
    ("car_dammage", CAR_DAMAGE),
    ("ctrl_steer", CTRL_STEER),
    ("ctrl_accelCmd", CTRL_ACCEL),
    ("ctrl_brakeCmd", CTRL_BRAKE),
    ("ctrl_clutchCmd", CTRL_CLUTCH),
    ("ctrl_gear", CTRL_GEAR),
    ("trkpos_seg", POSITION_SEGMENT),
    ("trkpos_toStart", POSITION_TO_START),
    ("trkpos_toRight", POSITION_TO_RIGHT),
    ("trkpos_toMiddle", POSITION_TO_MIDDLE),
    ("trkpos_toLeft", POSITION_TO_LEFT),
    ("seg_id", SEGMENT_ID),
    ("seg_type", SEGMENT_TYPE),
    ("seg_length", SEGMENT_LENGTH),
    ("seg_width", SEGMENT_WIDTH),
    ("seg_radius", SEGMENT_RADIUS),
    ("seg_vertex", SEGMENT_VERTEX),
    ("seg_angle", SEGMENT_ANGLE),
    ("seg_next", SEGMENT_NEXT),
    ("track_nseg", TRACK_SEGMENTS),
    ("track_length", TRACK_LENGTH),
    ("situation_currentTime", SITUATION_TIME),
    ("RM_CAR_STATE_FINISH", STATE_FINISH as usize),
    ("TR_RGT", TURN_RIGHT as usize),
    ("TR_LFT", TURN_LEFT as usize),
    ("ROB_IDENT", ROBOT_INTERFACE as usize),
];

/// A robot's init function: fills the `tRobotItf` at `pt` for driver `index`.
pub type InitFunction = unsafe extern "C" fn(index: c_int, pt: *mut c_void) -> c_int;

/// tModInfo: one driver the module offers.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct ModInfo {
    /// The driver's short name.
    pub name: *const c_char,
    /// Its description.
    pub desc: *const c_char,
    /// Its init function.
    pub init: Option<InitFunction>,
    /// The framework version (ROB_IDENT = 0).
    pub gf_id: c_uint,
    /// The driver's index, as `idx` in the race file.
    pub index: c_int,
    /// Priority (unused).
    pub prio: c_int,
    /// Magic number (unused).
    pub magic: c_int,
}

/// rbNewTrack.
pub type NewTrack = unsafe extern "C" fn(
    index: c_int,
    track: *mut c_void,
    car_handle: *mut c_void,
    car_parm_handle: *mut *mut c_void,
    situation: *mut c_void,
);
/// rbNewRace, rbEndRace and rbDrive.
pub type CarCallback = unsafe extern "C" fn(index: c_int, car: *mut c_void, situation: *mut c_void);
/// rbPitCmd.
pub type PitCommand =
    unsafe extern "C" fn(index: c_int, car: *mut c_void, situation: *mut c_void) -> c_int;
/// rbShutdown.
pub type Shutdown = unsafe extern "C" fn(index: c_int);

/// tRobotItf: the callbacks of one driver.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct RobotItf {
    /// Called when the track is loaded; sets the car's setup.
    pub new_track: Option<NewTrack>,
    /// Called when the race starts.
    pub new_race: Option<CarCallback>,
    /// Called when the race ends.
    pub end_race: Option<CarCallback>,
    /// Called every robot step (about every 21 ms of simulated time).
    pub drive: Option<CarCallback>,
    /// Called at a pit stop.
    pub pit_command: Option<PitCommand>,
    /// Called when the module is released.
    pub shutdown: Option<Shutdown>,
    /// The driver's index.
    pub index: c_int,
}

/// Reads a value of type `T` at `offset` bytes from `base`.
///
/// # Safety
/// `base + offset` must hold a valid `T` (a field of a live TORCS structure at the
/// offsets above).
pub unsafe fn read<T: Copy>(base: *const c_void, offset: usize) -> T {
    // SAFETY: the caller guarantees a live structure with a T at this offset.
    unsafe { std::ptr::read_unaligned(base.cast::<u8>().add(offset).cast::<T>()) }
}

/// Writes `value` at `offset` bytes from `base`.
///
/// # Safety
/// As for [`read`], and the structure must be writable (the car's controls).
pub unsafe fn write<T: Copy>(base: *mut c_void, offset: usize, value: T) {
    // SAFETY: the caller guarantees a live, writable structure with a T at this offset.
    unsafe { std::ptr::write_unaligned(base.cast::<u8>().add(offset).cast::<T>(), value) }
}
