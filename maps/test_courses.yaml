format_version: 1
name: TowFleet test courses
floor:
  size_m: [32.0, 25.0]
  seed: 11
walls: []
areas:
- name: straight
  kind: other
  polygon: [[1.0, 2.0], [13.0, 2.0], [13.0, 4.0], [1.0, 4.0]]
- name: parallel
  kind: other
  polygon: [[17.0, 1.9], [29.0, 1.9], [29.0, 4.6], [17.0, 4.6]]
- name: s-curve
  kind: other
  polygon: [[1.0, 8.0], [11.0, 8.0], [11.0, 13.0], [1.0, 13.0]]
- name: t-junction
  kind: other
  polygon: [[17.0, 6.95], [29.0, 6.95], [29.0, 14.05], [17.0, 14.05]]
- name: left-90
  kind: other
  polygon: [[1.0, 16.0], [8.0, 16.0], [8.0, 23.0], [1.0, 23.0]]
- name: right-90
  kind: other
  polygon: [[17.0, 16.0], [24.0, 16.0], [24.0, 23.0], [17.0, 23.0]]
lanes:
- id: straight-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [2.0, 3.0]
  - [12.0, 3.0]
- id: parallel-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [18.0, 3.1]
  - {x: 21.4877, y: 3.1, arc_radius_m: 1.9}
  - {x: 23.4877, y: 3.6, arc_radius_m: 2.1}
  - [28.0, 3.6]
- id: parallel-yellow
  color: yellow
  rgb: [235, 185, 20]
  width_m: 0.05
  path:
  - [18.0, 3.0]
  - {x: 21.5, y: 3.0, arc_radius_m: 2.0}
  - {x: 23.5, y: 3.5, arc_radius_m: 2.0}
  - [28.0, 3.5]
- id: parallel-blue
  color: blue
  rgb: [25, 90, 200]
  width_m: 0.05
  path:
  - [18.0, 2.9]
  - {x: 21.5123, y: 2.9, arc_radius_m: 2.1}
  - {x: 23.5123, y: 3.4, arc_radius_m: 1.9}
  - [28.0, 3.4]
- id: s-curve-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [2.0, 9.0]
  - {x: 6.0, y: 9.0, arc_radius_m: 1.25}
  - {x: 6.0, y: 12.0, arc_radius_m: 1.25}
  - [10.0, 12.0]
- id: t-junction-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [18.0, 12.95]
  - [23.0, 12.95]
  - [23.0, 7.95]
- id: t-junction-yellow
  color: yellow
  rgb: [235, 185, 20]
  width_m: 0.05
  path:
  - [18.0, 13.05]
  - [28.0, 13.05]
- id: left-90-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [2.0, 17.0]
  - [7.0, 17.0]
  - [7.0, 22.0]
- id: right-90-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [18.0, 22.0]
  - [23.0, 22.0]
  - [23.0, 17.0]
stations:
- name: straight-start
  kind: pickup
  lane: straight-red
  pose: {x: 3.0, y: 3.0, yaw_rad: 0.0}
  area: straight
- name: straight-end
  kind: destination
  lane: straight-red
  pose: {x: 11.0, y: 3.0, yaw_rad: 0.0}
  area: straight
- name: parallel-start
  kind: pickup
  lane: parallel-yellow
  pose: {x: 19.0, y: 3.0, yaw_rad: 0.0}
  area: parallel
- name: parallel-end
  kind: destination
  lane: parallel-yellow
  pose: {x: 27.0, y: 3.5, yaw_rad: 0.0}
  area: parallel
- name: s-curve-start
  kind: pickup
  lane: s-curve-red
  pose: {x: 3.0, y: 9.0, yaw_rad: 0.0}
  area: s-curve
- name: s-curve-end
  kind: destination
  lane: s-curve-red
  pose: {x: 9.0, y: 12.0, yaw_rad: 0.0}
  area: s-curve
- name: t-junction-start
  kind: pickup
  lane: t-junction-red
  pose: {x: 19.0, y: 12.95, yaw_rad: 0.0}
  area: t-junction
- name: t-junction-end
  kind: destination
  lane: t-junction-red
  pose: {x: 23.0, y: 8.95, yaw_rad: -1.570796}
  area: t-junction
- name: left-90-start
  kind: pickup
  lane: left-90-red
  pose: {x: 3.0, y: 17.0, yaw_rad: 0.0}
  area: left-90
- name: left-90-end
  kind: destination
  lane: left-90-red
  pose: {x: 7.0, y: 21.0, yaw_rad: 1.570796}
  area: left-90
- name: right-90-start
  kind: pickup
  lane: right-90-red
  pose: {x: 19.0, y: 22.0, yaw_rad: 0.0}
  area: right-90
- name: right-90-end
  kind: destination
  lane: right-90-red
  pose: {x: 23.0, y: 18.0, yaw_rad: -1.570796}
  area: right-90
fiducial_dictionary: DICT_4X4_50
fiducials:
- {id: 0, x: 3.9, y: 3.27, yaw_rad: 0.0, size_m: 0.15}
- {id: 1, x: 11.9, y: 3.27, yaw_rad: 0.0, size_m: 0.15}
- {id: 2, x: 19.9, y: 3.37, yaw_rad: 0.0, size_m: 0.15}
- {id: 3, x: 27.9, y: 3.87, yaw_rad: 0.0, size_m: 0.15}
- {id: 4, x: 3.9, y: 9.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 5, x: 9.9, y: 12.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 6, x: 19.9, y: 12.67, yaw_rad: 0.0, size_m: 0.15}
- {id: 7, x: 23.27, y: 8.05, yaw_rad: -1.570796, size_m: 0.15}
- {id: 8, x: 3.9, y: 17.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 9, x: 7.27, y: 21.9, yaw_rad: 1.570796, size_m: 0.15}
- {id: 10, x: 19.9, y: 22.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 11, x: 23.27, y: 17.1, yaw_rad: -1.570796, size_m: 0.15}
- {id: 12, x: 4.75, y: 9.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 13, x: 6.28, y: 10.25, yaw_rad: 1.570796, size_m: 0.15}
- {id: 14, x: 7.25, y: 12.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 15, x: 23.0, y: 13.33, yaw_rad: 0.0, size_m: 0.15}
- {id: 16, x: 7.198, y: 16.802, yaw_rad: 0.0, size_m: 0.15}
- {id: 17, x: 23.198, y: 22.198, yaw_rad: 0.0, size_m: 0.15}
courses:
- name: straight
  lane: straight-red
  start: straight-start
  end: straight-end
  description: 8 m of straight red tape
- name: parallel
  lane: parallel-yellow
  start: parallel-start
  end: parallel-end
  description: follow the middle (yellow) of three tapes 0.10 m apart; the bundle jogs 0.5 m left
- name: s-curve
  lane: s-curve-red
  start: s-curve-start
  end: s-curve-end
  description: a left then a right 90 degree arc of radius 1.25 m
- name: t-junction
  lane: t-junction-red
  start: t-junction-start
  end: t-junction-end
  description: red and yellow run 0.10 m apart; at the T red turns right 90 degrees, yellow goes on
- name: left-90
  lane: left-90-red
  start: left-90-start
  end: left-90-end
  description: a sharp taped 90 degree left corner, 4 m before and after
- name: right-90
  lane: right-90-red
  start: right-90-start
  end: right-90-end
  description: a sharp taped 90 degree right corner, 4 m before and after
