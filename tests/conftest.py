import importlib.util
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

#: the Delaunay engines installed here (usdfracture.geometry.delaunay)
ENGINES = ["qhull"] + (["tetgen"] if importlib.util.find_spec("tetgen") is not None else [])


@pytest.fixture(scope="module", params=ENGINES)
def each_engine(request):
    """Each installed Delaunay engine in turn, for a test to pass as ``engine=``."""
    return request.param
