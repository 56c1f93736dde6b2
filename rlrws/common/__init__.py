"""The bottom of the warner: value types, the paper's parameters, the display mapping.

Everything else (prediction, MPC, baseline, core, the process shell, the simulators and the
rig) imports from here; this package imports nothing of the project's own but itself, so no
package of the project can form an import loop through it.
"""
