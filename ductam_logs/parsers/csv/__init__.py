"""Motion-capture and force-rig CSV: Vicon (``vicon-csv``), OptiTrack Motive (``motive-csv``),
force/torque rigs (``force-csv``) and what they share (:mod:`ductam_logs.parsers.csv.common`)."""
