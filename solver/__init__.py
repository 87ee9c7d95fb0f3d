"""The solver layer between the compiled kernels and the scenes.

``physics`` closed-form and law-based estimates (Peclet number, quasi-static error, skin mass
balance, equilibrium checks); ``policy`` the frozen numerics ``Policy`` (every calibrated
constant, with its reason); ``driver`` one scene on one grid through kernels.solve, and the
closed-form quasi-static model, as result dicts; ``resolution`` the rules (grid ladder,
Richardson, skin grid, split runs, quasi-static shortcut) and ``run``, which sweep.scene.run_scene
calls; ``schemes`` the paper's Eulerian scheme and the SciPy reference path.  Imports kernels,
never sweep; a "scene" is any object with sweep.scene.Scene's attributes.
"""
