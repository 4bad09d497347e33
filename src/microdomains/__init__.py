"""microdomains: growth-induced nematic microdomains of tip-shaped particles.

Reproduces Isensee & Bittihn, "Sensitive particle shape dependence of growth-induced
mesoscale nematic structure", with the model fixed in ``shared/MODEL.md``.

Modules (dependencies point one way)::

    shapes -> contact -> sim (state, neighbours, forces, integrators, run, io)
                    \\-> clusters -> stats          master (stands alone)
    figures <- netCDF files (+ shapes for outlines);  cli -> all of the above, thinly
"""

__version__ = "0.1.0"
