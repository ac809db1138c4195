format_version: 1
name: TowFleet tape courses
floor:
  size_m: [46.0, 27.0]
  seed: 13
walls: []
areas:
- name: arc-40cm
  kind: other
  polygon: [[1.0, 1.0], [11.0, 1.0], [11.0, 6.0], [1.0, 6.0]]
- name: arc-60cm
  kind: other
  polygon: [[12.5, 1.0], [22.5, 1.0], [22.5, 6.0], [12.5, 6.0]]
- name: arc-80cm
  kind: other
  polygon: [[24.0, 1.0], [34.0, 1.0], [34.0, 6.0], [24.0, 6.0]]
- name: arc-100cm
  kind: other
  polygon: [[35.5, 1.0], [45.5, 1.0], [45.5, 6.0], [35.5, 6.0]]
- name: left-45
  kind: other
  polygon: [[1.0, 7.5], [11.5355, 7.5], [11.5355, 13.0355], [1.0, 13.0355]]
- name: left-60
  kind: other
  polygon: [[13.0, 7.5], [22.5, 7.5], [22.5, 13.8301], [13.0, 13.8301]]
- name: left-120
  kind: other
  polygon: [[25.0, 7.5], [32.0, 7.5], [32.0, 13.8301], [25.0, 13.8301]]
- name: left-135
  kind: other
  polygon: [[33.5, 7.5], [40.5, 7.5], [40.5, 13.0355], [33.5, 13.0355]]
- name: right-45
  kind: other
  polygon: [[1.0, 15.9645], [11.5355, 15.9645], [11.5355, 21.5], [1.0, 21.5]]
- name: right-60
  kind: other
  polygon: [[13.0, 15.1699], [22.5, 15.1699], [22.5, 21.5], [13.0, 21.5]]
- name: right-120
  kind: other
  polygon: [[25.0, 15.1699], [32.0, 15.1699], [32.0, 21.5], [25.0, 21.5]]
- name: right-135
  kind: other
  polygon: [[33.5, 15.9645], [40.5, 15.9645], [40.5, 21.5], [33.5, 21.5]]
- name: red-orange
  kind: other
  polygon: [[1.0, 23.0], [13.0, 23.0], [13.0, 25.6], [1.0, 25.6]]
- name: blue-purple
  kind: other
  polygon: [[15.0, 23.0], [27.0, 23.0], [27.0, 25.6], [15.0, 25.6]]
- name: green-teal
  kind: other
  polygon: [[29.0, 23.0], [41.0, 23.0], [41.0, 25.6], [29.0, 25.6]]
lanes:
- id: arc-40cm-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [2.0, 2.0]
  - {x: 6.0, y: 2.0, arc_radius_m: 0.4}
  - {x: 6.0, y: 5.0, arc_radius_m: 0.4}
  - [10.0, 5.0]
- id: arc-60cm-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [13.5, 2.0]
  - {x: 17.5, y: 2.0, arc_radius_m: 0.6}
  - {x: 17.5, y: 5.0, arc_radius_m: 0.6}
  - [21.5, 5.0]
- id: arc-80cm-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [25.0, 2.0]
  - {x: 29.0, y: 2.0, arc_radius_m: 0.8}
  - {x: 29.0, y: 5.0, arc_radius_m: 0.8}
  - [33.0, 5.0]
- id: arc-100cm-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [36.5, 2.0]
  - {x: 40.5, y: 2.0, arc_radius_m: 1.0}
  - {x: 40.5, y: 5.0, arc_radius_m: 1.0}
  - [44.5, 5.0]
- id: left-45-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [2.0, 8.5]
  - [7.0, 8.5]
  - [10.5355, 12.0355]
- id: left-60-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [14.0, 8.5]
  - [19.0, 8.5]
  - [21.5, 12.8301]
- id: left-120-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [26.0, 8.5]
  - [31.0, 8.5]
  - [28.5, 12.8301]
- id: left-135-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [34.5, 8.5]
  - [39.5, 8.5]
  - [35.9645, 12.0355]
- id: right-45-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [2.0, 20.5]
  - [7.0, 20.5]
  - [10.5355, 16.9645]
- id: right-60-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [14.0, 20.5]
  - [19.0, 20.5]
  - [21.5, 16.1699]
- id: right-120-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [26.0, 20.5]
  - [31.0, 20.5]
  - [28.5, 16.1699]
- id: right-135-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [34.5, 20.5]
  - [39.5, 20.5]
  - [35.9645, 16.9645]
- id: red-orange-red
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [2.0, 24.0]
  - {x: 5.5, y: 24.0, arc_radius_m: 2.0}
  - {x: 7.5, y: 24.5, arc_radius_m: 2.0}
  - [12.0, 24.5]
- id: red-orange-orange
  color: orange
  rgb: [235, 120, 30]
  width_m: 0.05
  path:
  - [2.0, 24.1]
  - {x: 5.4877, y: 24.1, arc_radius_m: 1.9}
  - {x: 7.4877, y: 24.6, arc_radius_m: 2.1}
  - [12.0, 24.6]
- id: blue-purple-blue
  color: blue
  rgb: [25, 90, 200]
  width_m: 0.05
  path:
  - [16.0, 24.0]
  - {x: 19.5, y: 24.0, arc_radius_m: 2.0}
  - {x: 21.5, y: 24.5, arc_radius_m: 2.0}
  - [26.0, 24.5]
- id: blue-purple-purple
  color: purple
  rgb: [130, 50, 160]
  width_m: 0.05
  path:
  - [16.0, 24.1]
  - {x: 19.4877, y: 24.1, arc_radius_m: 1.9}
  - {x: 21.4877, y: 24.6, arc_radius_m: 2.1}
  - [26.0, 24.6]
- id: green-teal-green
  color: green
  rgb: [20, 150, 70]
  width_m: 0.05
  path:
  - [30.0, 24.0]
  - {x: 33.5, y: 24.0, arc_radius_m: 2.0}
  - {x: 35.5, y: 24.5, arc_radius_m: 2.0}
  - [40.0, 24.5]
- id: green-teal-teal
  color: teal
  rgb: [0, 140, 140]
  width_m: 0.05
  path:
  - [30.0, 24.1]
  - {x: 33.4877, y: 24.1, arc_radius_m: 1.9}
  - {x: 35.4877, y: 24.6, arc_radius_m: 2.1}
  - [40.0, 24.6]
stations:
- name: arc-40cm-start
  kind: pickup
  lane: arc-40cm-red
  pose: {x: 3.0, y: 2.0, yaw_rad: 0.0}
  area: arc-40cm
- name: arc-40cm-end
  kind: destination
  lane: arc-40cm-red
  pose: {x: 9.0, y: 5.0, yaw_rad: 0.0}
  area: arc-40cm
- name: arc-60cm-start
  kind: pickup
  lane: arc-60cm-red
  pose: {x: 14.5, y: 2.0, yaw_rad: 0.0}
  area: arc-60cm
- name: arc-60cm-end
  kind: destination
  lane: arc-60cm-red
  pose: {x: 20.5, y: 5.0, yaw_rad: 0.0}
  area: arc-60cm
- name: arc-80cm-start
  kind: pickup
  lane: arc-80cm-red
  pose: {x: 26.0, y: 2.0, yaw_rad: 0.0}
  area: arc-80cm
- name: arc-80cm-end
  kind: destination
  lane: arc-80cm-red
  pose: {x: 32.0, y: 5.0, yaw_rad: 0.0}
  area: arc-80cm
- name: arc-100cm-start
  kind: pickup
  lane: arc-100cm-red
  pose: {x: 37.5, y: 2.0, yaw_rad: 0.0}
  area: arc-100cm
- name: arc-100cm-end
  kind: destination
  lane: arc-100cm-red
  pose: {x: 43.5, y: 5.0, yaw_rad: 0.0}
  area: arc-100cm
- name: left-45-start
  kind: pickup
  lane: left-45-red
  pose: {x: 3.0, y: 8.5, yaw_rad: 0.0}
  area: left-45
- name: left-45-end
  kind: destination
  lane: left-45-red
  pose: {x: 9.8284, y: 11.3284, yaw_rad: 0.785398}
  area: left-45
- name: left-60-start
  kind: pickup
  lane: left-60-red
  pose: {x: 15.0, y: 8.5, yaw_rad: 0.0}
  area: left-60
- name: left-60-end
  kind: destination
  lane: left-60-red
  pose: {x: 21.0, y: 11.9641, yaw_rad: 1.047195}
  area: left-60
- name: left-120-start
  kind: pickup
  lane: left-120-red
  pose: {x: 27.0, y: 8.5, yaw_rad: 0.0}
  area: left-120
- name: left-120-end
  kind: destination
  lane: left-120-red
  pose: {x: 29.0, y: 11.9641, yaw_rad: 2.094398}
  area: left-120
- name: left-135-start
  kind: pickup
  lane: left-135-red
  pose: {x: 35.5, y: 8.5, yaw_rad: 0.0}
  area: left-135
- name: left-135-end
  kind: destination
  lane: left-135-red
  pose: {x: 36.6716, y: 11.3284, yaw_rad: 2.356194}
  area: left-135
- name: right-45-start
  kind: pickup
  lane: right-45-red
  pose: {x: 3.0, y: 20.5, yaw_rad: 0.0}
  area: right-45
- name: right-45-end
  kind: destination
  lane: right-45-red
  pose: {x: 9.8284, y: 17.6716, yaw_rad: -0.785398}
  area: right-45
- name: right-60-start
  kind: pickup
  lane: right-60-red
  pose: {x: 15.0, y: 20.5, yaw_rad: 0.0}
  area: right-60
- name: right-60-end
  kind: destination
  lane: right-60-red
  pose: {x: 21.0, y: 17.0359, yaw_rad: -1.047195}
  area: right-60
- name: right-120-start
  kind: pickup
  lane: right-120-red
  pose: {x: 27.0, y: 20.5, yaw_rad: 0.0}
  area: right-120
- name: right-120-end
  kind: destination
  lane: right-120-red
  pose: {x: 29.0, y: 17.0359, yaw_rad: -2.094398}
  area: right-120
- name: right-135-start
  kind: pickup
  lane: right-135-red
  pose: {x: 35.5, y: 20.5, yaw_rad: 0.0}
  area: right-135
- name: right-135-end
  kind: destination
  lane: right-135-red
  pose: {x: 36.6716, y: 17.6716, yaw_rad: -2.356194}
  area: right-135
- name: red-orange-start
  kind: pickup
  lane: red-orange-red
  pose: {x: 3.0, y: 24.0, yaw_rad: 0.0}
  area: red-orange
- name: red-orange-end
  kind: destination
  lane: red-orange-red
  pose: {x: 11.0, y: 24.5, yaw_rad: 0.0}
  area: red-orange
- name: blue-purple-start
  kind: pickup
  lane: blue-purple-blue
  pose: {x: 17.0, y: 24.0, yaw_rad: 0.0}
  area: blue-purple
- name: blue-purple-end
  kind: destination
  lane: blue-purple-blue
  pose: {x: 25.0, y: 24.5, yaw_rad: 0.0}
  area: blue-purple
- name: green-teal-start
  kind: pickup
  lane: green-teal-green
  pose: {x: 31.0, y: 24.0, yaw_rad: 0.0}
  area: green-teal
- name: green-teal-end
  kind: destination
  lane: green-teal-green
  pose: {x: 39.0, y: 24.5, yaw_rad: 0.0}
  area: green-teal
fiducial_dictionary: DICT_4X4_100
fiducials:
- {id: 0, x: 3.9, y: 2.27, yaw_rad: 0.0, size_m: 0.15}
- {id: 1, x: 9.9, y: 5.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 2, x: 15.4, y: 2.27, yaw_rad: 0.0, size_m: 0.15}
- {id: 3, x: 21.4, y: 5.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 4, x: 26.9, y: 2.27, yaw_rad: 0.0, size_m: 0.15}
- {id: 5, x: 32.9, y: 5.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 6, x: 38.4, y: 2.27, yaw_rad: 0.0, size_m: 0.15}
- {id: 7, x: 44.4, y: 5.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 8, x: 3.9, y: 8.78, yaw_rad: 0.0, size_m: 0.15}
- {id: 9, x: 10.6557, y: 11.7739, yaw_rad: 0.785398, size_m: 0.15}
- {id: 10, x: 15.9, y: 8.78, yaw_rad: 0.0, size_m: 0.15}
- {id: 11, x: 21.2162, y: 12.8785, yaw_rad: 1.047195, size_m: 0.15}
- {id: 12, x: 27.9, y: 8.78, yaw_rad: 0.0, size_m: 0.15}
- {id: 13, x: 28.7838, y: 12.8785, yaw_rad: 2.094398, size_m: 0.15}
- {id: 14, x: 36.4, y: 8.78, yaw_rad: 0.0, size_m: 0.15}
- {id: 15, x: 36.2261, y: 12.1557, yaw_rad: 2.356194, size_m: 0.15}
- {id: 16, x: 3.9, y: 20.78, yaw_rad: 0.0, size_m: 0.15}
- {id: 17, x: 10.6557, y: 17.2261, yaw_rad: -0.785398, size_m: 0.15}
- {id: 18, x: 15.9, y: 20.78, yaw_rad: 0.0, size_m: 0.15}
- {id: 19, x: 21.2162, y: 16.1215, yaw_rad: -1.047195, size_m: 0.15}
- {id: 20, x: 27.9, y: 20.78, yaw_rad: 0.0, size_m: 0.15}
- {id: 21, x: 28.7838, y: 16.1215, yaw_rad: -2.094398, size_m: 0.15}
- {id: 22, x: 36.4, y: 20.78, yaw_rad: 0.0, size_m: 0.15}
- {id: 23, x: 36.2261, y: 16.8443, yaw_rad: -2.356194, size_m: 0.15}
- {id: 24, x: 3.9, y: 23.73, yaw_rad: 0.0, size_m: 0.15}
- {id: 25, x: 11.9, y: 24.23, yaw_rad: 0.0, size_m: 0.15}
- {id: 26, x: 17.9, y: 23.73, yaw_rad: 0.0, size_m: 0.15}
- {id: 27, x: 25.9, y: 24.23, yaw_rad: 0.0, size_m: 0.15}
- {id: 28, x: 31.9, y: 23.73, yaw_rad: 0.0, size_m: 0.15}
- {id: 29, x: 39.9, y: 24.23, yaw_rad: 0.0, size_m: 0.15}
- {id: 30, x: 5.6, y: 2.27, yaw_rad: 0.0, size_m: 0.15}
- {id: 31, x: 6.28, y: 4.6, yaw_rad: 1.570796, size_m: 0.15}
- {id: 32, x: 16.9, y: 2.27, yaw_rad: 0.0, size_m: 0.15}
- {id: 33, x: 17.78, y: 2.6, yaw_rad: 1.570796, size_m: 0.15}
- {id: 34, x: 17.78, y: 4.4, yaw_rad: 1.570796, size_m: 0.15}
- {id: 35, x: 18.1, y: 5.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 36, x: 28.2, y: 2.27, yaw_rad: 0.0, size_m: 0.15}
- {id: 37, x: 29.28, y: 2.8, yaw_rad: 1.570796, size_m: 0.15}
- {id: 38, x: 29.28, y: 4.2, yaw_rad: 1.570796, size_m: 0.15}
- {id: 39, x: 29.8, y: 5.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 40, x: 39.5, y: 2.27, yaw_rad: 0.0, size_m: 0.15}
- {id: 41, x: 40.77, y: 3.0, yaw_rad: 1.570796, size_m: 0.15}
- {id: 42, x: 40.77, y: 4.0, yaw_rad: 1.570796, size_m: 0.15}
- {id: 43, x: 41.5, y: 5.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 44, x: 7.198, y: 8.302, yaw_rad: 0.0, size_m: 0.15}
- {id: 45, x: 19.198, y: 8.302, yaw_rad: 0.0, size_m: 0.15}
- {id: 46, x: 31.198, y: 8.698, yaw_rad: 0.0, size_m: 0.15}
- {id: 47, x: 39.77, y: 8.5, yaw_rad: 0.0, size_m: 0.15}
- {id: 48, x: 7.198, y: 20.698, yaw_rad: 0.0, size_m: 0.15}
- {id: 49, x: 19.198, y: 20.698, yaw_rad: 0.0, size_m: 0.15}
- {id: 50, x: 31.198, y: 20.698, yaw_rad: 0.0, size_m: 0.15}
- {id: 51, x: 39.77, y: 20.5, yaw_rad: 0.0, size_m: 0.15}
courses:
- name: arc-40cm
  lane: arc-40cm-red
  start: arc-40cm-start
  end: arc-40cm-end
  description: a left then a right 90 degree taped arc of radius 0.4 m
- name: arc-60cm
  lane: arc-60cm-red
  start: arc-60cm-start
  end: arc-60cm-end
  description: a left then a right 90 degree taped arc of radius 0.6 m
- name: arc-80cm
  lane: arc-80cm-red
  start: arc-80cm-start
  end: arc-80cm-end
  description: a left then a right 90 degree taped arc of radius 0.8 m
- name: arc-100cm
  lane: arc-100cm-red
  start: arc-100cm-start
  end: arc-100cm-end
  description: a left then a right 90 degree taped arc of radius 1.0 m
- name: left-45
  lane: left-45-red
  start: left-45-start
  end: left-45-end
  description: a sharp taped 45 degree left corner, 5 m before and after
- name: left-60
  lane: left-60-red
  start: left-60-start
  end: left-60-end
  description: a sharp taped 60 degree left corner, 5 m before and after
- name: left-120
  lane: left-120-red
  start: left-120-start
  end: left-120-end
  description: a sharp taped 120 degree left corner, 5 m before and after
- name: left-135
  lane: left-135-red
  start: left-135-start
  end: left-135-end
  description: a sharp taped 135 degree left corner, 5 m before and after
- name: right-45
  lane: right-45-red
  start: right-45-start
  end: right-45-end
  description: a sharp taped 45 degree right corner, 5 m before and after
- name: right-60
  lane: right-60-red
  start: right-60-start
  end: right-60-end
  description: a sharp taped 60 degree right corner, 5 m before and after
- name: right-120
  lane: right-120-red
  start: right-120-start
  end: right-120-end
  description: a sharp taped 120 degree right corner, 5 m before and after
- name: right-135
  lane: right-135-red
  start: right-135-start
  end: right-135-end
  description: a sharp taped 135 degree right corner, 5 m before and after
- name: red-orange
  lane: red-orange-red
  start: red-orange-start
  end: red-orange-end
  description: follow red with orange tape 0.10 m to its left; the pair jogs 0.5 m left
- name: blue-purple
  lane: blue-purple-blue
  start: blue-purple-start
  end: blue-purple-end
  description: follow blue with purple tape 0.10 m to its left; the pair jogs 0.5 m left
- name: green-teal
  lane: green-teal-green
  start: green-teal-start
  end: green-teal-end
  description: follow green with teal tape 0.10 m to its left; the pair jogs 0.5 m left
