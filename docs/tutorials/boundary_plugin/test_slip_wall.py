from pysph_lite.testing import check_boundary

from slip_wall import SlipWall


def test_slip_wall():
    check_boundary(SlipWall)
