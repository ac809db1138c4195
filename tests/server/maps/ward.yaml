# A small test floor for the dispatcher's tests: a blue corridor, a green branch
# to a ward meeting it at a T, a red lane side by side with blue, and a yellow
# lane that touches nothing (its station is unreachable).
format_version: 1
name: test-ward
floor:
  size_m: [20.0, 10.0]
lanes:
  - id: blue-main
    color: blue
    rgb: [30, 90, 200]
    path: [[1.0, 2.0], [19.0, 2.0]]
  - id: green-ward
    color: green
    rgb: [40, 160, 70]
    path: [[10.0, 2.0], [10.0, 8.0]]
  - id: red-side
    color: red
    rgb: [200, 40, 40]
    path: [[12.0, 2.15], [19.0, 2.15]]
  - id: yellow-island
    color: yellow
    rgb: [230, 200, 30]
    path: [[2.0, 8.0], [6.0, 8.0]]
stations:
  - {name: Lobby, kind: pickup, lane: blue-main, pose: {x: 2.0, y: 2.0, yaw_rad: 0.0}}
  - {name: Ward A, kind: destination, lane: green-ward, pose: {x: 10.0, y: 7.5, yaw_rad: 1.5708}}
  - {name: Radiology, kind: destination, lane: blue-main, pose: {x: 18.0, y: 2.0, yaw_rad: 0.0}}
  - {name: Cardiology, kind: destination, lane: red-side, pose: {x: 16.0, y: 2.15, yaw_rad: 0.0}}
  - {name: Charger 1, kind: charger, lane: blue-main, pose: {x: 5.0, y: 2.0, yaw_rad: 3.1416}}
  - {name: Charger 2, kind: charger, lane: green-ward, pose: {x: 10.0, y: 5.0, yaw_rad: 1.5708}}
  - {name: Depot, kind: depot, lane: blue-main, pose: {x: 8.0, y: 2.0, yaw_rad: 0.0}}
  - {name: Island, kind: pickup, lane: yellow-island, pose: {x: 4.0, y: 8.0, yaw_rad: 0.0}}
