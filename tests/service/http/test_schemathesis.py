"""A bounded schemathesis run against the live OpenAPI: no input makes the service answer 5xx.

Driven through hypothesis directly (schemathesis's pytest plugin does not load on pytest 9).
"""

import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error


def test_no_generated_request_gets_a_5xx(server):
    schema = schemathesis.openapi.from_url(f"{server.url}/openapi.json")
    operations = [result.ok() for result in schema.get_all_operations()]
    assert {op.path for op in operations} >= {"/v1/plan", "/v1/metric", "/v1/model", "/healthz", "/readyz"}
    calls = 0
    for operation in operations:

        @given(case=operation.as_strategy())
        @settings(
            max_examples=25, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True, database=None
        )
        def check(case):
            nonlocal calls
            response = case.call(timeout=30)
            calls += 1
            case.validate_response(response, checks=[not_a_server_error])

        check()
    assert calls >= 5 * 10
