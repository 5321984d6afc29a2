name: bad-syntax
vehicle:
  quad_mass_kg: 1.0
  load_mass_kg: 0.146: 2
