"""HTTP clients: :class:`GraspClient` (sync) and :class:`AsyncGraspClient`, in httpx's style.

Points go as binary float32 little-endian xyz by default (``encoding="binary"``), the parameters
in the query string; ``encoding="json"`` sends the JSON body instead. Connection errors and 503
answers are retried with exponential back-off; other errors raise at once.
"""

from __future__ import annotations

import asyncio
import time
from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any, Generic, TypeVar

import httpx
import pydantic_core
from numpy.typing import ArrayLike

from screwgrasp_client.bodies import (
    Encoding,
    EnvContacts,
    Vec,
    _metric_body,
    build_plan_request,
    build_pointcloud2_request,
)
from screwgrasp_client.errors import GraspServiceError, ServiceUnavailableError, TransportError, error_for_status
from screwgrasp_client.evaluation import Evaluation
from screwgrasp_client.scoring import ScoreResult, build_score_request, score_fields
from screwgrasp_client.types import MetricResult, PlanResult


def _result(response: httpx.Response) -> dict[str, Any]:
    try:
        body = pydantic_core.from_json(response.content) if response.content else {}
    except ValueError:
        body = {}
    if response.status_code >= 400:
        raise error_for_status(response.status_code, body)
    if not isinstance(body, dict):
        raise GraspServiceError("the service answered something that is not a JSON object", code="bad_response")
    return body


TransportT = TypeVar("TransportT", httpx.BaseTransport, httpx.AsyncBaseTransport)
HttpT = TypeVar("HttpT", httpx.Client, httpx.AsyncClient)


class _Base(ABC, Generic[TransportT, HttpT]):
    """What the sync and async clients share: the options, the retry policy and the httpx client."""

    _http: HttpT

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        *,
        token: str | None = None,
        timeout: float = 30.0,
        retries: int = 2,
        encoding: Encoding = "binary",
        transport: TransportT | None = None,
    ) -> None:
        self.base_url = base_url.rstrip("/")
        self.retries = int(retries)
        self.encoding: Encoding = encoding
        self._headers = {"authorization": f"Bearer {token}"} if token else {}
        self._timeout = timeout
        self._http = self._make_http(transport)

    @abstractmethod
    def _make_http(self, transport: TransportT | None) -> HttpT:
        """The httpx client (sync or async) on ``transport``."""

    @contextmanager
    def _transport_errors(self) -> Iterator[None]:
        """Httpx's timeouts and transport failures as the client's errors (``timeout``, ``unreachable``)."""
        try:
            yield
        except httpx.TimeoutException as exc:
            raise GraspServiceError(str(exc) or "timed out", code="timeout") from exc
        except httpx.TransportError as exc:
            raise TransportError(f"cannot reach {self.base_url}: {exc}", code="unreachable") from exc

    def _should_retry(self, exc: GraspServiceError, attempt: int) -> bool:
        return isinstance(exc, ServiceUnavailableError | TransportError) and attempt < self.retries

    @staticmethod
    def _backoff(attempt: int) -> float:
        return float(min(2.0, 0.1 * 2**attempt))


class GraspClient(_Base[httpx.BaseTransport, httpx.Client]):
    """Synchronous client of the screwgrasp HTTP API.

    Args:
        base_url: The service, e.g. ``http://127.0.0.1:8000``.
        token: Bearer token when the service has ``SCREWGRASP_API_TOKEN`` set.
        timeout: Seconds per request.
        retries: Retries on connection errors and 503.
        encoding: ``binary`` (float32 body, the default) or ``json``.
        transport: An httpx transport (tests inject ``httpx.MockTransport``).
    """

    def _make_http(self, transport: httpx.BaseTransport | None) -> httpx.Client:
        return httpx.Client(base_url=self.base_url, headers=self._headers, timeout=self._timeout, transport=transport)

    def __enter__(self) -> GraspClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection pool."""
        self._http.close()

    def _request(self, method: str, path: str, **kwargs: Any) -> dict[str, Any]:
        attempt = 0
        while True:
            try:
                with self._transport_errors():
                    response = self._http.request(method, path, **kwargs)
                return _result(response)
            except GraspServiceError as exc:
                if not self._should_retry(exc, attempt):
                    raise
                time.sleep(self._backoff(attempt))
                attempt += 1

    def plan(
        self,
        points: ArrayLike,
        *,
        screw_axis: Vec | None = None,
        screw_point: Vec | None = None,
        screw_l: Vec | None = None,
        screw_m: Vec | None = None,
        env_contacts: EnvContacts | None = None,
        up: Vec | None = None,
        cloud_filter: str | None = None,
        segment: str | None = None,
        object_hint: Vec | None = None,
        frame_id: str | None = None,
        stamp_ns: int | None = None,
        format: str | None = None,
        certify: bool | None = None,
        rerank: int | None = None,
        max_poses: int | None = None,
        threshold: float | None = None,
        grid_pitch: float | None = None,
        scorer: str | None = None,
        heuristic: str | None = None,
        bbox_method: str | None = None,
        include: Sequence[str] | None = None,
        gripper: Mapping[str, Any] | None = None,
        screws: Sequence[Mapping[str, Any]] | None = None,
        load: Mapping[str, Any] | None = None,
        contact: Mapping[str, Any] | None = None,
    ) -> PlanResult:
        """Plan grasps of one object's cloud (N, 3) for a task screw (axis + point, or l + m).

        ``screws`` gives a sequence instead: ``[{"axis", "point", "angle", "env_contacts"?}, ...]``
        (screws as at the start, moving with the object; radians); :attr:`PlanResult.sequence`
        then holds the segments and their grasps, and ``poses`` are the first grasp's.

        ``cloud_filter`` (``robust`` or ``none``) and ``segment`` (``none``, or ``auto`` for a scene
        crop, with ``object_hint`` a point near the wanted object, shape (3,), metres) say how the
        service conditions the cloud; :attr:`PlanResult.cloud` reports what it kept and removed.
        ``gripper`` names a shipped hand (``{"name": "robotiq_2f_85"}``; ``franka_panda_hand`` by
        default) with any lengths over it (``{"max_opening": 0.085}``), or gives every length.
        ``rerank``: how many of the network's best cells the service solves by the exact SOCP and
        tries first (their poses carry :attr:`Pose.eta`; ``0``: the network's order alone).
        ``load``: the object's ``mass`` (kg), ``com``, and a task load, ``force`` (N) at ``point``
        and ``torque`` (N m), request frame; ``contact``: the metric's ``mu``, ``mu_env``, ``e_r`` (m),
        ``f_max`` (the grasp force, N); either scored by the exact SOCP (``scorer_reason`` says so).
        ``format="ros"`` adds :attr:`PlanResult.ros`: the poses as ``geometry_msgs/PoseStamped`` and
        ``moveit_msgs/Grasp`` (stamped ``stamp_ns``, the cloud's time in ns).
        ``include`` names the heavy parts of the answer to add (it is lean by default): ``grid``
        (every cell), ``region_points`` (:attr:`PlanResult.region_indices` and
        :attr:`PlanResult.region_scores`), ``point_scores`` (:attr:`PlanResult.point_scores`).
        Options left ``None`` take the service's defaults.
        """
        options = {k: v for k, v in locals().items() if k not in ("self", "points")}
        return PlanResult.from_json(
            self._request("POST", "/v1/plan", **build_plan_request(points, self.encoding, options))
        )

    def plan_pointcloud2(self, message: bytes | bytearray | memoryview, **options: Any) -> PlanResult:
        """Plan a ``sensor_msgs/PointCloud2`` as it is: ``message`` its serialised (CDR) bytes.

        The service reads the points (skipping invalid ones of a cloud that is not dense) and takes
        the header's ``frame_id`` and stamp; ``options`` are :meth:`plan`'s (``format="ros"`` for
        the answer as PoseStamped and moveit_msgs/Grasp, stamped as the cloud).
        """
        args = build_pointcloud2_request(message, dict(options))
        return PlanResult.from_json(self._request("POST", "/v1/plan", **args))

    def score(
        self,
        points: ArrayLike,
        grasps: ArrayLike,
        *,
        convention: str | None = None,
        widths: ArrayLike | None = None,
        depths: ArrayLike | None = None,
        screw_axis: Vec | None = None,
        screw_point: Vec | None = None,
        screw_l: Vec | None = None,
        screw_m: Vec | None = None,
        screws: Sequence[Mapping[str, Any]] | None = None,
        env_contacts: EnvContacts | None = None,
        up: Vec | None = None,
        cloud_filter: str | None = None,
        segment: str | None = None,
        object_hint: Vec | None = None,
        frame_id: str | None = None,
        bbox_method: str | None = None,
        gripper: Mapping[str, Any] | None = None,
        load: Mapping[str, Any] | None = None,
        contact: Mapping[str, Any] | None = None,
    ) -> ScoreResult:
        """Re-rank candidate grasps (K, 4, 4) of one object's cloud (N, 3) for a task screw (or ``screws``).

        ``grasps`` are poses in ``convention`` (``screwgrasp``, our TCP, by default; ``graspgen``,
        ``anygrasp``, ``contact_graspnet``, ``gpd``); ``widths`` (K,) the generator's openings, metres
        (the fingers start there; default wide open); ``depths`` (K,) anygrasp's per-grasp depth.
        The service closes the fingers on the cloud, solves the task's SOCP at the contacts and
        answers every candidate ranked (:attr:`ScoreResult.candidates`; :attr:`ScoreResult.best`),
        each with its eta, contacts, normals and, where it cannot grasp, the reason. The other
        options are :meth:`plan`'s.
        """
        options = {k: v for k, v in locals().items() if k not in ("self", "points", "grasps")}
        args = build_score_request(points, self.encoding, score_fields(grasps, options))
        return ScoreResult.from_json(self._request("POST", "/v1/score", **args))

    def metric(
        self, *, c1: Vec, n1: Vec, c2: Vec, n2: Vec, l: Vec, env: EnvContacts | None = None, **params: Any
    ) -> MetricResult:
        """The SOCP metric of one contact pair in the object frame (params: mu, e_r, mass, ...)."""
        return MetricResult.from_json(
            self._request("POST", "/v1/metric", json=_metric_body(c1, n1, c2, n2, l, env, params))
        )

    def model(self) -> dict[str, Any]:
        """The service's model card."""
        return self._request("GET", "/v1/model")

    def submit_evaluation(self, trial: dict[str, Any], *, k: int | None = None, m: int | None = None) -> Evaluation:
        """Queue a trial document (:func:`screwgrasp_client.trials.make_trial`) for the FGE worker."""
        body = {"trial": trial, **({"k": k} if k is not None else {}), **({"m": m} if m is not None else {})}
        return Evaluation.from_json(self._request("POST", "/v1/evaluations", json=body))

    def evaluation(self, evaluation_id: str) -> Evaluation:
        """Where an evaluation stands, and its FGE once done."""
        return Evaluation.from_json(self._request("GET", f"/v1/evaluations/{evaluation_id}"))

    def wait_evaluation(self, evaluation_id: str, *, timeout: float = 300.0, poll: float = 0.2) -> Evaluation:
        """Poll an evaluation until it is ``done`` or ``failed``.

        Raises:
            GraspServiceError: still unfinished after ``timeout`` seconds (code ``timeout``).
        """
        deadline = time.monotonic() + timeout
        while True:
            evaluation = self.evaluation(evaluation_id)
            if evaluation.finished:
                return evaluation
            if time.monotonic() > deadline:
                raise GraspServiceError(f"evaluation {evaluation_id} unfinished after {timeout} s", code="timeout")
            time.sleep(poll)

    def ready(self) -> bool:
        """Whether the service has loaded its network (``/readyz``)."""
        try:
            return bool(self._http.get("/readyz").status_code == 200)
        except httpx.TransportError:
            return False


class AsyncGraspClient(_Base[httpx.AsyncBaseTransport, httpx.AsyncClient]):
    """Asynchronous client of the screwgrasp HTTP API (the arguments of :class:`GraspClient`)."""

    def _make_http(self, transport: httpx.AsyncBaseTransport | None) -> httpx.AsyncClient:
        return httpx.AsyncClient(
            base_url=self.base_url, headers=self._headers, timeout=self._timeout, transport=transport
        )

    async def __aenter__(self) -> AsyncGraspClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    async def aclose(self) -> None:
        """Close the connection pool."""
        await self._http.aclose()

    async def _request(self, method: str, path: str, **kwargs: Any) -> dict[str, Any]:
        attempt = 0
        while True:
            try:
                with self._transport_errors():
                    response = await self._http.request(method, path, **kwargs)
                return _result(response)
            except GraspServiceError as exc:
                if not self._should_retry(exc, attempt):
                    raise
                await asyncio.sleep(self._backoff(attempt))
                attempt += 1

    async def plan(self, points: ArrayLike, **options: Any) -> PlanResult:
        """As :meth:`GraspClient.plan`."""
        args = build_plan_request(points, self.encoding, dict(options))
        return PlanResult.from_json(await self._request("POST", "/v1/plan", **args))

    async def plan_pointcloud2(self, message: bytes | bytearray | memoryview, **options: Any) -> PlanResult:
        """As :meth:`GraspClient.plan_pointcloud2`."""
        args = build_pointcloud2_request(message, dict(options))
        return PlanResult.from_json(await self._request("POST", "/v1/plan", **args))

    async def score(self, points: ArrayLike, grasps: ArrayLike, **options: Any) -> ScoreResult:
        """As :meth:`GraspClient.score`."""
        args = build_score_request(points, self.encoding, score_fields(grasps, options))
        return ScoreResult.from_json(await self._request("POST", "/v1/score", **args))

    async def metric(
        self, *, c1: Vec, n1: Vec, c2: Vec, n2: Vec, l: Vec, env: EnvContacts | None = None, **params: Any
    ) -> MetricResult:
        """As :meth:`GraspClient.metric`."""
        body = _metric_body(c1, n1, c2, n2, l, env, params)
        return MetricResult.from_json(await self._request("POST", "/v1/metric", json=body))

    async def submit_evaluation(
        self, trial: dict[str, Any], *, k: int | None = None, m: int | None = None
    ) -> Evaluation:
        """Queue a trial document for the FGE worker."""
        body = {"trial": trial, **({"k": k} if k is not None else {}), **({"m": m} if m is not None else {})}
        return Evaluation.from_json(await self._request("POST", "/v1/evaluations", json=body))

    async def evaluation(self, evaluation_id: str) -> Evaluation:
        """Where an evaluation stands, and its FGE once done."""
        return Evaluation.from_json(await self._request("GET", f"/v1/evaluations/{evaluation_id}"))

    async def model(self) -> dict[str, Any]:
        """The service's model card."""
        return await self._request("GET", "/v1/model")
