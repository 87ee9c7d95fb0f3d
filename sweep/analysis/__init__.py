"""Analyses built on run_scene: the critical drying rate (``critical``), a fracture map's
critical curves (``fracture``), a scene's space-time fields (``fields``) and the fit of the model
to measured curves (``fit``)."""
