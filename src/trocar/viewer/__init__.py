"""See a run: the web viewer (replay and live), teleoperation and video (the ``viewer`` extra).

Only the command-line tool imports this package. :mod:`trocar.viewer.replay` and
:mod:`trocar.viewer.video` need no web server; the viewer and teleoperation modules import
``viser``.
"""
