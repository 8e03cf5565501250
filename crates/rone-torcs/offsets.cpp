// Prints the byte offsets and sizes the rone robot module relies on, measured with
// offsetof against the TORCS 1.3.7 headers (x86-64). The module's constants are
// checked against this program's output by tests/layout.rs.
#include <stddef.h>
#include <stdio.h>
#include <car.h>
#include <track.h>
#include <raceman.h>
#include <robot.h>
#include <tgf.h>

#define SHOW(name, value) printf("%s %lu\n", name, (unsigned long)(value))

int main(void) {
    SHOW("sizeof_tModInfo", sizeof(tModInfo));
    SHOW("sizeof_tRobotItf", sizeof(tRobotItf));
    SHOW("sizeof_tCarElt", sizeof(tCarElt));
    SHOW("car_steerLock", offsetof(tCarElt, _steerLock));
    SHOW("car_pos_X", offsetof(tCarElt, _pos_X));
    SHOW("car_pos_Y", offsetof(tCarElt, _pos_Y));
    SHOW("car_yaw", offsetof(tCarElt, _yaw));
    SHOW("car_speed_x", offsetof(tCarElt, _speed_x));
    SHOW("car_speed_y", offsetof(tCarElt, _speed_y));
    SHOW("car_trkPos", offsetof(tCarElt, _trkPos));
    SHOW("car_state", offsetof(tCarElt, _state));
    SHOW("car_distRaced", offsetof(tCarElt, _distRaced));
    SHOW("car_laps", offsetof(tCarElt, _laps));
    SHOW("car_curLapTime", offsetof(tCarElt, _curLapTime));
    SHOW("car_gear", offsetof(tCarElt, _gear));
    SHOW("car_dammage", offsetof(tCarElt, _dammage));
    SHOW("ctrl_steer", offsetof(tCarElt, _steerCmd));
    SHOW("ctrl_accelCmd", offsetof(tCarElt, _accelCmd));
    SHOW("ctrl_brakeCmd", offsetof(tCarElt, _brakeCmd));
    SHOW("ctrl_clutchCmd", offsetof(tCarElt, _clutchCmd));
    SHOW("ctrl_gear", offsetof(tCarElt, _gearCmd));
    SHOW("trkpos_seg", offsetof(tTrkLocPos, seg));
    SHOW("trkpos_toStart", offsetof(tTrkLocPos, toStart));
    SHOW("trkpos_toRight", offsetof(tTrkLocPos, toRight));
    SHOW("trkpos_toMiddle", offsetof(tTrkLocPos, toMiddle));
    SHOW("trkpos_toLeft", offsetof(tTrkLocPos, toLeft));
    SHOW("seg_id", offsetof(tTrackSeg, id));
    SHOW("seg_type", offsetof(tTrackSeg, type));
    SHOW("seg_length", offsetof(tTrackSeg, length));
    SHOW("seg_width", offsetof(tTrackSeg, width));
    SHOW("seg_radius", offsetof(tTrackSeg, radius));
    SHOW("seg_vertex", offsetof(tTrackSeg, vertex));
    SHOW("seg_angle", offsetof(tTrackSeg, angle));
    SHOW("seg_next", offsetof(tTrackSeg, next));
    SHOW("track_length", offsetof(tTrack, length));
    SHOW("track_nseg", offsetof(tTrack, nseg));
    SHOW("situation_currentTime", offsetof(tSituation, currentTime));
    SHOW("TR_RGT", TR_RGT);
    SHOW("TR_LFT", TR_LFT);
    SHOW("RM_CAR_STATE_FINISH", RM_CAR_STATE_FINISH);
    SHOW("ROB_IDENT", ROB_IDENT);
    return 0;
}
