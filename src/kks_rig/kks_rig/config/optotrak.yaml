# Optotrak-style camera of the virtual Kansas Knee Simulator, format
# kneesim-optotrak/1. All values SI (m, s, rad, Hz); degrees only in comments.
#
# Noise convention: *_rms_m is the 3-D RMS error of one point; each of the
# three axes gets an independent Gaussian with sd = rms / sqrt(3)
# (0.1 mm RMS -> 57.7 um per camera axis; 0.5 mm -> 0.289 mm per axis).
# 0.1 mm RMS and 100 Hz are the commonly quoted Optotrak figures (METHODS
# Appendix A8, unverified); the stylus error and latency are our choices.
format: kneesim-optotrak/1
seed: 14243                       # every random draw (digitization, marker noise) follows from it
frame_rate_hz: 100.0
frame_phase_s: 0.0                # frame k is exposed at frame_phase_s + k / frame_rate_hz (simulation time)
latency_s: 0.01                   # frame published this long after its exposure (simulation time)
marker_noise_rms_m: 1.0e-4        # per marker and frame, camera frame
digitization_noise_rms_m: 5.0e-4  # per digitized landmark, once at set-up (stylus)
visibility_cone_rad: 1.2217305    # 70 deg: an IRED facing further than this from the camera drops out
min_markers: 3                    # a rigid body with fewer visible markers is invalid for the frame

# Camera frame ("optotrak"): z along the optical axis toward look_at_m, x to
# the image right, y down (optical-frame convention). World is the rig frame
# (REP 103: x anterior, y left, z up; ankle pivot at the origin, knee centre
# about 0.42 m above it at mounting). The camera stands anterolateral, 2.6 m
# from the knee, so the lateral marker plates face it through the whole
# flexion range (flexion turns them about the M-L axis).
geometry_side: right              # the positions below are for a right knee (lateral = -y); mirrored in y for a left knee
camera:
  position_m: [1.0, -2.4, 0.6]
  look_at_m: [0.0, 0.0, 0.42]
  up: [0.0, 0.0, 1.0]

# Marker plates (4 IREDs each) in body coordinates (= specimen frame at the
# reference pose). The plate frame -- origin centre_m, x = u_axis, z = normal,
# y = z cross x -- is the rigid body's marker frame: the frame poses are
# reported in and landmarks are digitized in. layout_m: marker (x, y) in the
# plate frame. Femur and tibia plates sit on the potting fixtures, 16 cm from
# the joint line, 6 cm lateral of the shaft; the patella plate stands on bone
# screws 3 cm anterolateral of the patella. Normals point lateral and 17 deg
# anterior.
marker_bodies:
  femur:
    centre_m: [0.0, -0.06, 0.16]
    normal: [0.3, -1.0, 0.0]
    u_axis: [0.0, 0.0, 1.0]
    layout_m: [[0.03, 0.0], [0.0, 0.025], [-0.03, 0.0], [0.0, -0.035]]
  tibia:
    centre_m: [0.0, -0.06, -0.16]
    normal: [0.3, -1.0, 0.0]
    u_axis: [0.0, 0.0, 1.0]
    layout_m: [[0.03, 0.0], [0.0, 0.025], [-0.03, 0.0], [0.0, -0.035]]
  patella:
    centre_m: [0.07, -0.04, 0.02]
    normal: [0.3, -1.0, 0.0]
    u_axis: [0.0, 0.0, 1.0]
    layout_m: [[0.02, 0.0], [0.0, 0.018], [-0.02, 0.0], [0.0, -0.025]]
