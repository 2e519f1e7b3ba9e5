"""Many renders: in this process by default, or on Dask's distributed scheduler, on the
processes of one machine or the workers of a cluster.

- ``sweep.sweep`` (``shadelab.sweep``): a frame for every combination of some fields' values,
  with a labelled contact sheet, as the lecture's tables of spheres;
- ``animate.animate`` (``shadelab.animate``): fields going from one value to another over the
  frames, the camera turning about its ``look_at``, to a video or a folder of frames;
- ``tiles.render_tiled``: one image rendered as bands of rows, bit for bit the whole one.

``params`` reads the ``--set`` values, ``cluster`` says where the work runs, ``jobs`` what a
worker receives and does, ``folder`` keeps a folder of frames resumable, ``sheet`` lays out a
contact sheet. Dask is imported only when work goes to a cluster.
"""
