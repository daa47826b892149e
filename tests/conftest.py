import importlib.util
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

#: the Delaunay engines installed here (usdfracture.delaunay)
ENGINES = ["qhull"] + (["tetgen"] if importlib.util.find_spec("tetgen") is not None else [])


@pytest.fixture(scope="module", params=ENGINES)
def each_engine(request):
    """Run a module's tests once per installed Delaunay engine (``pytestmark = usefixtures``)."""
    before = os.environ.get("USDFRACTURE_DELAUNAY")
    os.environ["USDFRACTURE_DELAUNAY"] = request.param
    yield request.param
    if before is None:
        os.environ.pop("USDFRACTURE_DELAUNAY", None)
    else:
        os.environ["USDFRACTURE_DELAUNAY"] = before
