name: bad-unknown-key
vehicel: {quad_mass_kg: 1.0, load_mass_kg: 0.146, cable_length_m: 0.65,
          inertia_kgm2: [0.04352, 0.04352, 0.07072]}
controller: {kp: [-1.75, -1.75, -4.0], kd: [-1.5, -1.5, -3.0], k_swing: -2.0, alpha: 20.0}
reference: {kind: hover, position_m: [0, 0, 2]}
