"""Classical radiosity (Goral et al. 1984; Cohen and Greenberg 1985): the diffuse
inter-reflection that the lecture's ambient term Ia ka Od stands in for, computed on patches.

Every surface is split into small flat patches (``patches``, cut along contacts), each assumed to leave the same
radiosity B in every direction. How much of patch i's view patch j fills, the form factor
F_ij, comes from five z-buffer renders around i's centre (``hemicube``); the light leaving
each patch is its emission plus the reflected share of what arrives,

    B_i = E_i + rho_i sum_j F_ij B_j + rho_i sky_i Ia,

solved by shooting the patch of most unshot power first (``solve``), and the camera's view
is rasterized with the inter-reflected light interpolated over it, the lights' direct terms
and the emitters' direct light (``direct``) computed per pixel (``display``).
``radiosity_render`` runs the whole, keeping each geometry's form factors.
"""

from .display import Display, display
from .hemicube import FormFactors, form_factor_bytes, form_factors
from .patches import MAX_PATCHES, Patches, split
from .render import (PendingGeometry, RadiosityGeometry, RadiosityRender, clear_cache, pending_geometry,
                     radiosity_geometry, radiosity_render)
from .solve import Solution, solve

__all__ = ["MAX_PATCHES", "Display", "FormFactors", "Patches", "PendingGeometry", "RadiosityGeometry",
           "RadiosityRender", "Solution", "clear_cache", "display", "form_factor_bytes", "form_factors",
           "pending_geometry", "radiosity_geometry", "radiosity_render", "solve", "split"]
