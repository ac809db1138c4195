format_version: 1
name: TowFleet demo hospital
floor:
  size_m: [50.0, 34.0]
  seed: 7
walls:
- points: [[3.5, 0.5], [0.5, 0.5], [0.5, 33.5], [49.5, 33.5], [49.5, 0.5], [8.5, 0.5]]
  thickness_m: 0.15
- points: [[12.0, 15.0], [17.0, 15.0]]
  thickness_m: 0.15
- points: [[19.0, 15.0], [27.0, 15.0]]
  thickness_m: 0.15
- points: [[29.0, 15.0], [37.0, 15.0]]
  thickness_m: 0.15
- points: [[39.0, 15.0], [49.5, 15.0]]
  thickness_m: 0.15
- points: [[12.0, 19.0], [19.0, 19.0]]
  thickness_m: 0.15
- points: [[21.0, 19.0], [30.0, 19.0]]
  thickness_m: 0.15
- points: [[32.0, 19.0], [41.05, 19.0]]
  thickness_m: 0.15
- points: [[43.05, 19.0], [49.5, 19.0]]
  thickness_m: 0.15
- points: [[12.0, 0.5], [12.0, 15.0]]
  thickness_m: 0.15
- points: [[12.0, 19.0], [12.0, 33.5]]
  thickness_m: 0.15
- points: [[24.0, 0.5], [24.0, 15.0]]
  thickness_m: 0.15
- points: [[32.0, 0.5], [32.0, 15.0]]
  thickness_m: 0.15
- points: [[25.5, 19.0], [25.5, 33.5]]
  thickness_m: 0.15
- points: [[38.0, 19.0], [38.0, 33.5]]
  thickness_m: 0.15
areas:
- name: lobby
  kind: lobby
  polygon: [[0.5, 0.5], [12.0, 0.5], [12.0, 33.5], [0.5, 33.5]]
- name: main-corridor
  kind: corridor
  polygon: [[12.0, 15.0], [49.5, 15.0], [49.5, 19.0], [12.0, 19.0]]
- name: radiology
  kind: radiology
  polygon: [[12.0, 0.5], [24.0, 0.5], [24.0, 15.0], [12.0, 15.0]]
- name: lab
  kind: lab
  polygon: [[24.0, 0.5], [32.0, 0.5], [32.0, 15.0], [24.0, 15.0]]
- name: cardiology
  kind: cardiology
  polygon: [[32.0, 0.5], [49.5, 0.5], [49.5, 15.0], [32.0, 15.0]]
- name: ward-a
  kind: ward
  polygon: [[12.0, 19.0], [25.5, 19.0], [25.5, 33.5], [12.0, 33.5]]
- name: ward-b
  kind: ward
  polygon: [[25.5, 19.0], [38.0, 19.0], [38.0, 33.5], [25.5, 33.5]]
- name: depot
  kind: depot
  polygon: [[38.0, 19.0], [49.5, 19.0], [49.5, 33.5], [38.0, 33.5]]
lanes:
- id: red-radiology
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [6.1, 2.0]
  - {x: 6.1, y: 16.8, arc_radius_m: 1.9}
  - [18.0, 16.8]
  - [18.0, 8.0]
  - [13.5, 8.0]
- id: blue-lab
  color: blue
  rgb: [25, 90, 200]
  width_m: 0.05
  path:
  - [6.0, 2.0]
  - {x: 6.0, y: 16.9, arc_radius_m: 2.0}
  - [28.0, 16.9]
  - [28.0, 3.5]
- id: yellow-cardiology
  color: yellow
  rgb: [235, 185, 20]
  width_m: 0.05
  path:
  - [5.9, 2.0]
  - {x: 5.9, y: 17.0, arc_radius_m: 2.1}
  - [38.0, 17.0]
  - {x: 38.0, y: 9.0, arc_radius_m: 1.5}
  - [44.0, 9.0]
- id: green-ward-a
  color: green
  rgb: [20, 150, 70]
  width_m: 0.05
  path:
  - [14.0, 29.0]
  - [20.0, 29.0]
  - [20.0, 17.1]
  - [42.1, 17.1]
  - [42.1, 21.5]
  - [47.5, 21.5]
- id: purple-ward-b
  color: purple
  rgb: [130, 50, 160]
  width_m: 0.05
  path:
  - [37.4, 29.0]
  - [31.0, 29.0]
  - [31.0, 17.2]
  - [42.0, 17.2]
  - [42.0, 25.0]
  - [47.5, 25.0]
- id: yellow-depot
  color: yellow
  rgb: [235, 185, 20]
  width_m: 0.05
  path:
  - [41.9, 20.0]
  - [41.9, 28.5]
  - [47.5, 28.5]
- id: red-depot
  color: red
  rgb: [200, 30, 40]
  width_m: 0.05
  path:
  - [41.8, 26.0]
  - [41.8, 31.5]
  - [47.5, 31.5]
stations:
- name: lobby-1
  kind: pickup
  lane: red-radiology
  pose: {x: 6.1, y: 4.5, yaw_rad: 1.570796}
  area: lobby
- name: lobby-2
  kind: pickup
  lane: blue-lab
  pose: {x: 6.0, y: 8.0, yaw_rad: 1.570796}
  area: lobby
- name: lobby-3
  kind: pickup
  lane: yellow-cardiology
  pose: {x: 5.9, y: 11.5, yaw_rad: 1.570796}
  area: lobby
- name: ward-a-1
  kind: pickup
  lane: green-ward-a
  pose: {x: 16.5, y: 29.0, yaw_rad: 0.0}
  area: ward-a
- name: ward-a-2
  kind: pickup
  lane: green-ward-a
  pose: {x: 20.0, y: 24.0, yaw_rad: -1.570796}
  area: ward-a
- name: ward-b-1
  kind: pickup
  lane: purple-ward-b
  pose: {x: 33.5, y: 29.0, yaw_rad: -3.141593}
  area: ward-b
- name: ward-b-2
  kind: pickup
  lane: purple-ward-b
  pose: {x: 31.0, y: 24.0, yaw_rad: -1.570796}
  area: ward-b
- name: radiology-1
  kind: destination
  lane: red-radiology
  pose: {x: 18.0, y: 12.0, yaw_rad: -1.570796}
  area: radiology
- name: radiology-2
  kind: destination
  lane: red-radiology
  pose: {x: 15.5, y: 8.0, yaw_rad: -3.141593}
  area: radiology
- name: lab-1
  kind: destination
  lane: blue-lab
  pose: {x: 28.0, y: 10.5, yaw_rad: -1.570796}
  area: lab
- name: lab-2
  kind: destination
  lane: blue-lab
  pose: {x: 28.0, y: 6.0, yaw_rad: -1.570796}
  area: lab
- name: cardiology-1
  kind: destination
  lane: yellow-cardiology
  pose: {x: 38.0, y: 12.5, yaw_rad: -1.570796}
  area: cardiology
- name: cardiology-2
  kind: destination
  lane: yellow-cardiology
  pose: {x: 41.5, y: 9.0, yaw_rad: 0.0}
  area: cardiology
- name: charger-1
  kind: charger
  lane: green-ward-a
  pose: {x: 45.5, y: 21.5, yaw_rad: 0.0}
  area: depot
- name: charger-2
  kind: charger
  lane: purple-ward-b
  pose: {x: 45.5, y: 25.0, yaw_rad: 0.0}
  area: depot
- name: charger-3
  kind: charger
  lane: yellow-depot
  pose: {x: 45.5, y: 28.5, yaw_rad: 0.0}
  area: depot
- name: depot
  kind: depot
  lane: red-depot
  pose: {x: 45.5, y: 31.5, yaw_rad: 0.0}
  area: depot
- name: lobby-4
  kind: pickup
  lane: yellow-cardiology
  pose: {x: 5.9, y: 6.25, yaw_rad: 1.570796}
  area: lobby
- name: lobby-5
  kind: pickup
  lane: red-radiology
  pose: {x: 6.1, y: 9.75, yaw_rad: 1.570796}
  area: lobby
- name: lobby-6
  kind: pickup
  lane: blue-lab
  pose: {x: 6.0, y: 13.25, yaw_rad: 1.570796}
  area: lobby
- name: ward-a-3
  kind: pickup
  lane: green-ward-a
  pose: {x: 18.5, y: 29.0, yaw_rad: 0.0}
  area: ward-a
- name: ward-a-4
  kind: pickup
  lane: green-ward-a
  pose: {x: 20.0, y: 25.75, yaw_rad: -1.570796}
  area: ward-a
- name: ward-a-5
  kind: pickup
  lane: green-ward-a
  pose: {x: 20.0, y: 21.5, yaw_rad: -1.570796}
  area: ward-a
- name: ward-a-6
  kind: pickup
  lane: green-ward-a
  pose: {x: 20.0, y: 19.5, yaw_rad: -1.570796}
  area: ward-a
- name: ward-a-7
  kind: pickup
  lane: green-ward-a
  pose: {x: 20.0, y: 27.5, yaw_rad: -1.570796}
  area: ward-a
- name: ward-b-3
  kind: pickup
  lane: purple-ward-b
  pose: {x: 31.0, y: 25.75, yaw_rad: -1.570796}
  area: ward-b
- name: ward-b-4
  kind: pickup
  lane: purple-ward-b
  pose: {x: 31.0, y: 21.5, yaw_rad: -1.570796}
  area: ward-b
- name: ward-b-5
  kind: pickup
  lane: purple-ward-b
  pose: {x: 31.0, y: 19.5, yaw_rad: -1.570796}
  area: ward-b
- name: ward-b-6
  kind: pickup
  lane: purple-ward-b
  pose: {x: 31.0, y: 27.5, yaw_rad: -1.570796}
  area: ward-b
- name: ward-b-7
  kind: pickup
  lane: purple-ward-b
  pose: {x: 35.3, y: 29.0, yaw_rad: -3.141593}
  area: ward-b
fiducial_dictionary: DICT_4X4_50
fiducials:
- {id: 0, x: 6.37, y: 5.4, yaw_rad: 1.570796, size_m: 0.15}
- {id: 1, x: 6.37, y: 8.9, yaw_rad: 1.570796, size_m: 0.15}
- {id: 2, x: 5.62, y: 12.4, yaw_rad: 1.570796, size_m: 0.15}
- {id: 3, x: 17.4, y: 29.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 4, x: 20.27, y: 23.1, yaw_rad: -1.570796, size_m: 0.15}
- {id: 5, x: 32.6, y: 29.27, yaw_rad: -3.141593, size_m: 0.15}
- {id: 6, x: 31.27, y: 23.1, yaw_rad: -1.570796, size_m: 0.15}
- {id: 7, x: 18.27, y: 11.1, yaw_rad: -1.570796, size_m: 0.15}
- {id: 8, x: 14.6, y: 8.27, yaw_rad: -3.141593, size_m: 0.15}
- {id: 9, x: 28.27, y: 9.6, yaw_rad: -1.570796, size_m: 0.15}
- {id: 10, x: 28.27, y: 5.1, yaw_rad: -1.570796, size_m: 0.15}
- {id: 11, x: 38.27, y: 11.6, yaw_rad: -1.570796, size_m: 0.15}
- {id: 12, x: 42.4, y: 9.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 13, x: 46.4, y: 21.78, yaw_rad: 0.0, size_m: 0.15}
- {id: 14, x: 46.4, y: 25.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 15, x: 46.4, y: 28.77, yaw_rad: 0.0, size_m: 0.15}
- {id: 16, x: 46.4, y: 31.77, yaw_rad: 0.0, size_m: 0.15}
- {id: 17, x: 6.38, y: 14.9, yaw_rad: 1.570796, size_m: 0.15}
- {id: 18, x: 8.0, y: 16.52, yaw_rad: 0.0, size_m: 0.15}
- {id: 19, x: 17.7242, y: 16.5242, yaw_rad: 0.0, size_m: 0.15}
- {id: 20, x: 18.198, y: 7.802, yaw_rad: -1.570796, size_m: 0.15}
- {id: 21, x: 27.7242, y: 16.6242, yaw_rad: 0.0, size_m: 0.15}
- {id: 22, x: 37.7242, y: 16.7242, yaw_rad: 0.0, size_m: 0.15}
- {id: 23, x: 38.27, y: 10.5, yaw_rad: -1.570796, size_m: 0.15}
- {id: 24, x: 39.5, y: 9.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 25, x: 20.198, y: 29.198, yaw_rad: 0.0, size_m: 0.15}
- {id: 26, x: 20.2758, y: 17.3758, yaw_rad: -1.570796, size_m: 0.15}
- {id: 27, x: 42.37, y: 17.1, yaw_rad: 0.0, size_m: 0.15}
- {id: 28, x: 42.3758, y: 21.7758, yaw_rad: 1.570796, size_m: 0.15}
- {id: 29, x: 30.802, y: 29.198, yaw_rad: -3.141593, size_m: 0.15}
- {id: 30, x: 31.2758, y: 17.4758, yaw_rad: -1.570796, size_m: 0.15}
- {id: 31, x: 41.62, y: 25.0, yaw_rad: 1.570796, size_m: 0.15}
- {id: 32, x: 41.52, y: 28.5, yaw_rad: 1.570796, size_m: 0.15}
- {id: 33, x: 41.63, y: 20.0, yaw_rad: 1.570796, size_m: 0.15}
- {id: 34, x: 41.53, y: 31.5, yaw_rad: 1.570796, size_m: 0.15}
- {id: 35, x: 41.53, y: 26.0, yaw_rad: 1.570796, size_m: 0.15}
- {id: 36, x: 5.62, y: 7.15, yaw_rad: 1.570796, size_m: 0.15}
- {id: 37, x: 6.37, y: 10.65, yaw_rad: 1.570796, size_m: 0.15}
- {id: 38, x: 6.37, y: 14.15, yaw_rad: 1.570796, size_m: 0.15}
- {id: 39, x: 19.4, y: 29.28, yaw_rad: 0.0, size_m: 0.15}
- {id: 40, x: 20.27, y: 24.85, yaw_rad: -1.570796, size_m: 0.15}
- {id: 41, x: 20.27, y: 20.6, yaw_rad: -1.570796, size_m: 0.15}
- {id: 42, x: 20.27, y: 18.6, yaw_rad: -1.570796, size_m: 0.15}
- {id: 43, x: 20.27, y: 26.6, yaw_rad: -1.570796, size_m: 0.15}
- {id: 44, x: 31.27, y: 24.85, yaw_rad: -1.570796, size_m: 0.15}
- {id: 45, x: 31.27, y: 20.6, yaw_rad: -1.570796, size_m: 0.15}
- {id: 46, x: 31.27, y: 18.6, yaw_rad: -1.570796, size_m: 0.15}
- {id: 47, x: 31.27, y: 26.6, yaw_rad: -1.570796, size_m: 0.15}
- {id: 48, x: 34.4, y: 29.27, yaw_rad: -3.141593, size_m: 0.15}
