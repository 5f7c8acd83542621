# screwgrasp service image: CPU only, non-root, the service as entrypoint.
#   docker build -t screwgrasp .
#   docker run --rm -p 8000:8000 -p 50051:50051 screwgrasp
FROM python:3.11-slim-bookworm

# The CPU build of torch (PyPI's default wheel is the multi-GB CUDA build).
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    NUMBA_CACHE_DIR=/app/.numba-cache \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# libusb-1.0-0: open3d's import needs it; libgomp1: OpenMP runtime of open3d and torch;
# libegl1, libegl-mesa0, libgl1-mesa-dri: Mesa's software EGL for pybullet's eglRenderer (the
# harness's camera; without them it falls back to TinyRenderer).
RUN apt-get update \
    && apt-get install -y --no-install-recommends libusb-1.0-0 libgomp1 libegl1 libegl-mesa0 libgl1-mesa-dri \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY constraints.txt ./
RUN pip install --index-url "${TORCH_INDEX_URL}" torch==2.13.0 \
    && pip install -c constraints.txt open3d-cpu

COPY pyproject.toml README.md ./
COPY proto ./proto
COPY scripts ./scripts
COPY screwmetric ./screwmetric
COPY models ./models
COPY service ./service
COPY sim_harness ./sim_harness
COPY screwgrasp ./screwgrasp
COPY client ./client
# The warm-up compiles the planner's numba loops into NUMBA_CACHE_DIR from the installed package
# (run from / so that it imports site-packages, as the entrypoint does, not /app's sources).
RUN pip install -c constraints.txt grpcio-tools \
    && scripts/gen_proto.sh python service/grpc/gen \
    && pip install -c constraints.txt . \
    && pip install -c constraints.txt ./client \
    && (cd / && python -c "from service.planner.pipeline import warm_up, network_scorer; warm_up(network_scorer())") \
    && useradd --create-home --uid 10001 --shell /usr/sbin/nologin screwgrasp \
    && chown -R screwgrasp:screwgrasp /app/.numba-cache \
    && mkdir -p /data && chown screwgrasp:screwgrasp /data

USER screwgrasp
ENV SCREWGRASP_EVALUATIONS_DB=/data/evaluations.sqlite3
EXPOSE 8000 50051
HEALTHCHECK --interval=15s --timeout=3s --start-period=30s --retries=3 \
    CMD python -c "import urllib.request,sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2).status == 200 else 1)"
ENTRYPOINT ["screwgrasp"]
CMD ["serve", "--host", "0.0.0.0", "--port", "8000", "--grpc-port", "50051"]
