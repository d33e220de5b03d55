"""The sample convention every trajectory model and the windowed dataset share (fixed by the lead).

At control step t (15 Hz): ``PAST_FRAMES`` frames and motions at steps t-22, t-20, ..., t (stride 2,
about 1.5 s, ending at t inclusive) and ``FUTURE_POINTS`` future points at t+2, ..., t+44 (about 3 s).
Motions and future points are (x lateral, positive to the right [m]; y longitudinal, positive forward
[m]; v forward speed [m/s]) in the vehicle's body frame at t.
"""

CONTROL_HZ = 15.0  # the env's control rate: one step is 1/15 s
PAST_FRAMES = 12
FUTURE_POINTS = 22
STRIDE = 2
POINT_DT_S = STRIDE / CONTROL_HZ  # seconds between two past frames or two future points
VALUES = 3  # x, y, v
COMMANDS = ("turn_left", "turn_right", "keep_straight")  # command ids 0, 1, 2
PAST_OFFSETS = tuple(range(-STRIDE * (PAST_FRAMES - 1), 1, STRIDE))        # -22 .. 0
FUTURE_OFFSETS = tuple(range(STRIDE, STRIDE * FUTURE_POINTS + 1, STRIDE))  # 2 .. 44
SPAN_FRAMES = STRIDE * (PAST_FRAMES - 1) + 1  # 23 frames from t-22 to t
