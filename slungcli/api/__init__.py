"""The Python API of slung, exported by `import slungcli as slung`: what the `slung` command
does, for scripts and notebooks.

    import slungcli as slung
    m = slung.scenario(3)                                  # or slung.load_mission("file.yaml")
    m2 = m.with_values({"vehicle.load_mass_kg": 0.3})      # dotted keys, validated like a file
    traj = slung.plan(m)                                   # .duration_s, .sample(t)
    stab = slung.check(m)                                  # .stable, .eigenvalues, ...
    run = slung.simulate(m)                                # Run: .t, .load_position_m, ...
    run.write("run.mcap"); run = slung.read_log("run.mcap")
    result = slung.analyze(run, criteria={"swing.peak_deg": {"max": 10}})
    df = run.to_pandas()                                   # with pandas installed

The CLI is a shell over these functions: the warnings `slung sim` prints are `Run.warnings`,
the metrics and verdict of `slung analyze` are those of `analyze` (both call
`evaluate_record`), a bad mission file or log raises `MissionError` / `LogError` whose
`str()` is the line the CLI prints after ``slung: error: ``. Criteria that cannot be used
raise `CriteriaError` (a metric name, a limit, min above max; not a MissionError, because
criteria given to `analyze` are not part of a mission file).

Importing this module is cheap (no numpy, scipy, matplotlib, rich or yaml): each function
imports what it needs when it is called, so that `slung --help` stays fast.
"""
