"""beobot_drake: Beobot 2.0 (Siagian, Chang, Itti, JFR 2014) as a multi-rate Drake diagram."""

from beobot_drake.arithmetic_pins import pin_arithmetic

# Before numpy and VTK load (when this package is imported first, as by the ``beobot``
# command, the render worker and the experiment workers): threads and the CPU kernels
# that change a run's numbers (arithmetic_pins.py, README "Reproducibility").
pin_arithmetic()
