# The built-in lab: the study's room (section 3.4) with plate storage, pipetting station,
# plate sealer, plate reader and discard. Map frame in mm/deg; instrument frames have their
# origin at the touch corner (z up = face 1, x = face 2 outward, y = z x x; face3: +y|-y).
name: cmc_room
base:
  slam_error_mm: 50      # after SLAM navigation (MiR, study section 2.2)
  slam_error_deg: 2.0
  vl_error_mm: 10        # after VL-marker docking
  vl_error_deg: 0.5
  speed_mm_s: 400
  dock_time_s: 8
plate_grip_error_mm: 0.3
marker_moved_threshold_mm: 30   # above twice the VL docking error, or docking noise reads as a move
residual_threshold_mm: 0.25
localize: on_change             # CV+TF touches a known instrument again only when its marker moved (every_visit: the study)
cv_tf_docks: true               # CV+TF docks at the VL marker before looking for the instrument's marker
instruments:
  - name: plate_storage
    kind: storage
    slots: 12            # plates it holds, behind its one transfer nest
    pose_in_map: {xyz_mm: [400.0, 60.0, 200.0], rpy_deg: [0, 0, 180.0]}
    face3: -y
    box_mm: [200, 160, 100]
    marker: {id: 7, size_mm: 40, pose: {xyz_mm: [-150, 40, 0.1], rpy_deg: [0, 0, 0]}}
    touch: {points_per_face: [3, 2, 1], spacing_mm: 40, inset_mm: 12, depth_mm: 12}
    handover: {xyz_mm: [-90, 85, 0], rpy_deg: [0, 0, 90]}   # T_inst_handover: nest seat, plate long side along x
    nest: {pocket_mm: [129.0, 86.5], chamfer_mm: 2.0, lip_mm: 3.0}
    approach: {clearance_mm: 30, retreat_mm: 40, release_drop_mm: 1}
    run_s: 0
  - name: pipetting_station
    kind: processor
    pose_in_map: {xyz_mm: [2940.0, 1600.0, 200.0], rpy_deg: [0, 0, 270.0]}
    face3: -y
    # No clean box: the touch planes are a 3D-printed shell bolted on the front corner.
    touch_boxes:
      - {size_mm: [90, 90, 60], pose: {xyz_mm: [-45, 45, -30]}}        # the shell
      - {size_mm: [420, 330, 260], pose: {xyz_mm: [-230, 175, -150]}}  # the station body behind it
    marker: {id: 3, size_mm: 40, pose: {xyz_mm: [-160, 45, 0.1], rpy_deg: [0, 0, 0]}}
    touch: {points_per_face: [3, 2, 1], spacing_mm: 40, inset_mm: 12, depth_mm: 12}
    handover: {xyz_mm: [-230, 110, 0], rpy_deg: [0, 0, 90]}   # T_inst_handover: nest seat, plate long side along x
    nest: {pocket_mm: [128.5, 86.2], chamfer_mm: 1.0, lip_mm: 2.0}
    approach: {clearance_mm: 30, retreat_mm: 40, release_drop_mm: 1}
    run_s: 420
  - name: plate_sealer
    kind: processor
    pose_in_map: {xyz_mm: [5260.0, -1300.0, 200.0], rpy_deg: [0, 0, 90.0]}
    face3: -y
    box_mm: [320, 240, 220]
    marker: {id: 4, size_mm: 40, pose: {xyz_mm: [-150, 40, 0.1], rpy_deg: [0, 0, 0]}}
    touch: {points_per_face: [3, 2, 1], spacing_mm: 40, inset_mm: 12, depth_mm: 12}
    handover: {xyz_mm: [-190, 120, 0], rpy_deg: [0, 0, 90]}   # T_inst_handover: nest seat, plate long side along x
    nest: {pocket_mm: [129.5, 87.0], chamfer_mm: 3.0, lip_mm: 4.0}
    approach: {clearance_mm: 30, retreat_mm: 40, release_drop_mm: 1}
    run_s: 60
  - name: plate_reader
    kind: processor
    pose_in_map: {xyz_mm: [7200.0, 1560.0, 200.0], rpy_deg: [0, 0, 180.0]}
    face3: -y
    box_mm: [380, 300, 180]
    marker: {id: 5, size_mm: 40, pose: {xyz_mm: [-150, 40, 0.1], rpy_deg: [0, 0, 0]}}
    touch: {points_per_face: [3, 2, 1], spacing_mm: 40, inset_mm: 12, depth_mm: 12}
    handover: {xyz_mm: [-200, 150, 0], rpy_deg: [0, 0, 90]}   # T_inst_handover: nest seat, plate long side along x
    nest: {pocket_mm: [128.8, 86.5], chamfer_mm: 1.5, lip_mm: 3.0}
    approach: {clearance_mm: 30, retreat_mm: 40, release_drop_mm: 1}
    run_s: 180
  - name: discard
    kind: discard
    slots: 12            # plates it holds, behind its one transfer nest
    pose_in_map: {xyz_mm: [800.0, -2260.0, 200.0], rpy_deg: [0, 0, 360.0]}
    face3: -y
    box_mm: [200, 160, 100]
    marker: {id: 8, size_mm: 40, pose: {xyz_mm: [-150, 40, 0.1], rpy_deg: [0, 0, 0]}}
    touch: {points_per_face: [3, 2, 1], spacing_mm: 40, inset_mm: 12, depth_mm: 12}
    handover: {xyz_mm: [-90, 85, 0], rpy_deg: [0, 0, 90]}   # T_inst_handover: nest seat, plate long side along x
    nest: {pocket_mm: [131.0, 89.0], chamfer_mm: 3.0, lip_mm: 3.0}
    approach: {clearance_mm: 30, retreat_mm: 40, release_drop_mm: 1}
    run_s: 0
stations:
  - {name: storage, waypoint: {xy_mm: [0, 0], yaw_deg: 0}, vl_marker: vl_storage, instrument: plate_storage}
  - {name: pipetting_station, waypoint: {xy_mm: [3000, 1200], yaw_deg: 90}, vl_marker: vl_pipetting, instrument: pipetting_station}
  - {name: plate_sealer, waypoint: {xy_mm: [5200, -900], yaw_deg: -90}, vl_marker: vl_sealer, instrument: plate_sealer}
  - {name: plate_reader, waypoint: {xy_mm: [6800, 1500], yaw_deg: 0}, vl_marker: vl_reader, instrument: plate_reader}
  - {name: discard, waypoint: {xy_mm: [1200, -2200], yaw_deg: 180}, vl_marker: vl_discard, instrument: discard}
# The CMC protocol: storage -> pipetting station (Run) -> plate sealer (Run) -> plate reader (Run) -> discard.
protocol:
  - {station: storage, action: pick}
  - {station: pipetting_station, action: place}
  - {station: pipetting_station, action: run}
  - {station: pipetting_station, action: pick}
  - {station: plate_sealer, action: place}
  - {station: plate_sealer, action: run}
  - {station: plate_sealer, action: pick}
  - {station: plate_reader, action: place}
  - {station: plate_reader, action: run}
  - {station: plate_reader, action: pick}
  - {station: discard, action: place}
