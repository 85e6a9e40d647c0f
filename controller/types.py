"""Array types of the controller's signatures (shapes and units are in each docstring)."""

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
# Indices into an array's axis.
IndexArray = NDArray[np.intp]
# Which of an array's entries hold a property.
BoolArray = NDArray[np.bool_]
