"""The gRPC interface (grpcio): ``screwgrasp.v1.GraspPlanner``; code generated from proto/."""
