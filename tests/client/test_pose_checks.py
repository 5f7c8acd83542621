"""The client's reading of a plan's ``pose_checks``."""

from screwgrasp_client import PoseChecks


def test_a_count_grpc_leaves_out_reads_as_zero():
    # proto3 does not send a zero int32: a body from gRPC may lack any count
    checks = PoseChecks.from_json({"centres": 4, "candidates": 12, "collides": 12})
    assert checks == PoseChecks(4, 0, 12, 0, 0, 0, 12, 0, 0)


def test_the_summary_names_each_reason_and_the_steep_centres():
    checks = PoseChecks(
        centres=20,
        steep=2,
        candidates=54,
        too_wide=0,
        too_deep=30,
        below_support=3,
        collides=6,
        feasible=15,
        returned=10,
    )
    assert checks.summary() == (
        "poses: 10 of 15 feasible (54 tried: 30 out of the fingers' reach, 3 below the support, 6 colliding); "
        "2 of 20 grasp centres on a surface too steep for the pads"
    )
    nothing = PoseChecks(0, 0, 0, 0, 0, 0, 0, 0, 0)
    assert nothing.summary() == "poses: 0 of 0 feasible (0 tried); no occupied cell above the region's cut"
