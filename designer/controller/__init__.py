"""The discrete-time controllers: what the generated C runs, and its Python twin.

* :mod:`.flags` -- the status-flag registry of every controller;
* :mod:`.params` -- :func:`~.params.controller_params`, the plain data of a design that
  the templates and the Python reference share;
* :mod:`.reference` -- the Python reference of the generated ``bf_controller.c``;
* :mod:`.baselines` -- the ``simple`` and ``pid`` baselines (Python twins of the C core's);
* :mod:`.emit` -- rendering and writing the C files of a design.
"""
