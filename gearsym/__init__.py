"""gearsym: symbolic derivation and code generation for gear-train dynamics.

The pipeline stages can be called one by one; each returns a plain value:

>>> import gearsym
>>> train = gearsym.load_train("neither_shaft")
>>> model = gearsym.derive(train)
>>> model.state_names
('x_m', 'x_m_d')
"""

from gearsym._version import __version__
from gearsym.derive.first_order import first_order
from gearsym.derive.lagrange import lagrange
from gearsym.derive.mesh_coordinate import apply_mesh_coordinate
from gearsym.derive.nondim import nondimensionalise
from gearsym.derive.pipeline import DerivedModel, derive, load_model
from gearsym.derive.reduce import reduce_rigid_body
from gearsym.codegen.render import CodeBundle, generate
from gearsym.compile.system import System
from gearsym.derive.ode import OdeModel
from gearsym.errors import (
    CompileError,
    DerivationError,
    GearsymError,
    ModelFileError,
    OptionError,
    ParameterError,
    UnknownModelError,
)
from gearsym.models import Options, Train, builtin_models, load_train

__all__ = [
    "CodeBundle",
    "CompileError",
    "DerivationError",
    "DerivedModel",
    "GearsymError",
    "ModelFileError",
    "OdeModel",
    "OptionError",
    "Options",
    "ParameterError",
    "Train",
    "System",
    "UnknownModelError",
    "__version__",
    "apply_mesh_coordinate",
    "builtin_models",
    "derive",
    "first_order",
    "generate",
    "lagrange",
    "load_model",
    "load_train",
    "nondimensionalise",
    "reduce_rigid_body",
]
