# The C types of tree.py.
from shadelab.vec cimport vec3

ctypedef (vec3, double, vec3, double) bounce_t     # R, weight along R, T, weight along T
