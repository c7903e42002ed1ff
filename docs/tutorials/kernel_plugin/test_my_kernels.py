from pysph_lite.testing import check_kernel

from my_kernels import Poly6


def test_poly6():
    check_kernel(Poly6)
