# The study's mockup experiment (sections 3.3 and 4.1): one station with mockup1, an
# 87 x 95 x 42 mm printed cube with a chamfered aluminium handover holder and the marker
# on its top. `platehand experiment mockup` turns it from -90 to +90 deg about its axis.
name: mockup_bench
base:
  slam_error_mm: 50
  slam_error_deg: 2.0
  vl_error_mm: 10
  vl_error_deg: 0.5
  speed_mm_s: 400
  dock_time_s: 8
plate_grip_error_mm: 0.3
marker_moved_threshold_mm: 200   # the experiment turns the cube on purpose
residual_threshold_mm: 0.25
localize: every_visit            # the study touches at every visit
cv_tf_docks: false               # section 4.1: only VL docks at the VL marker; CV and CV+TF use SLAM alone
instruments:
  - name: mockup1
    kind: processor
    pose_in_map: {xyz_mm: [430, 70, 200], rpy_deg: [0, 0, 180]}
    face3: -y
    box_mm: [87, 95, 42]
    marker: {id: 11, size_mm: 40, pose: {xyz_mm: [-55, 60, 0.1], rpy_deg: [0, 0, 0]}}
    touch: {points_per_face: [3, 2, 1], spacing_mm: 40, inset_mm: 12, depth_mm: 12}
    handover: {xyz_mm: [-43.5, 47.5, 8], rpy_deg: [0, 0, 90]}
    nest: {pocket_mm: [128.6, 86.3], chamfer_mm: 2.0, lip_mm: 4.0}
    approach: {clearance_mm: 30, retreat_mm: 40, release_drop_mm: 1}
    run_s: 0
stations:
  - {name: mockup, waypoint: {xy_mm: [0, 0], yaw_deg: 0}, vl_marker: vl_mockup, instrument: mockup1}
protocol:
  - {station: mockup, action: place}
