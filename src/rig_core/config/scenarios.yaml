# Scenarios of the bogie roller rig model (rig_core.model.scenarios). SI units:
# speeds m/s (km/h / 3.6), rates m/s^2, torques N m, forces N in body axes (x, y left, z up).
# Sources: Shrestha, Spiryagin, Wu (2020), Sec. 3.2, 3.3, 5.1, 5.2.3 ("[P]").
scenarios:
  braking:
    description: "[P] Sec. 5.2.3: brake at 5.56 km/h, wet for 4 s then dry for 4 s, open-loop torque (until the controller exists), then release to free rolling"
    duration: 9.0
    speed: {initial: 1.5444}
    friction: [{t: 0.0, condition: wet}, {t: 4.0, condition: dry}]
    brake: [{t: 0.0, torque: [0.0, 0.0]}, {t: 0.2, torque: [9.0, 9.0]}, {t: 4.0, torque: [15.5, 15.5]}, {t: 8.0, torque: [0.0, 0.0]}]
