"""The cost model of ``rq plan`` (``railquake_cli.study.cost``): its calibration from the
committed exports and its validation against the measured wall times recorded in docs/
(docs/performance.md, "The cost model").

    python -m research.costmodel calibrate      # refit the constants from docs/reproduction/cases
    python -m research.costmodel validate       # predicted against measured, per study
"""
