"""The Eq 34 controller of Lantto (1999) as a python-control object: y [m] -> i_ref [A]."""

from amb_cosim import models
from amb_cosim.components.controllers.position import ControllerDesign


def design():
    lantto = models.machine(models.SHIPPED)
    eq34 = ControllerDesign.from_dict("eq34", lantto.load("controllers")["eq34"])
    return -eq34.to_control()  # negative feedback: the minus is the controller's own
