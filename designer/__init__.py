"""The design toolchain of bottomfollow, from the configuration down to the simulator.

Layers (each imports only the ones above it in this list):

* :mod:`.config` -- the TOML configuration as frozen, validated dataclasses;
* :mod:`.model` -- the symbolic (CasADi) design model: f_p of eq. (7), the exo-system (6);
* :mod:`.regulator` -- the regulator equations (10) and their collocation (table);
* :mod:`.design` -- gains (Algorithm 1, step 2), stability (Section 4), the pipeline;
* :mod:`.controller` -- controller parameters, flags, the Python reference of the
  generated C, the baselines ``simple`` and ``pid``, rendering the C;
* :mod:`.seabed` -- seabed profiles, grids, readers, the shipped catalogue;
* :mod:`.sim` -- the closed-loop simulator (plants, loop, C core, metrics, Monte Carlo);
* :mod:`.report` -- the reproduction of the paper's results;
* :mod:`.cli` -- the ``bottomfollow`` command line.
"""
