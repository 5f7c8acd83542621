# The processes of DESIGN.md section 7. Validate with `make compose-config`.
#   docker compose up --build --scale fge-worker=2
# Local equivalent without Docker: docs/deployment.md.
x-image: &image
  build:
    context: .
    dockerfile: Dockerfile
  image: screwgrasp:latest

services:
  service:
    <<: *image
    command: ["serve", "--host", "0.0.0.0", "--port", "8000", "--grpc-port", "50051"]
    environment:
      SCREWGRASP_DASK_SCHEDULER: tcp://dask-scheduler:8786
      SCREWGRASP_EVALUATIONS_DB: /data/evaluations.sqlite3
      SCREWGRASP_API_TOKEN: ${SCREWGRASP_API_TOKEN:-}
    volumes:
      - service-data:/data
    ports:
      - "8000:8000"
      - "50051:50051"
    depends_on:
      dask-scheduler:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=2).status != 200)"]
      interval: 15s
      timeout: 3s
      retries: 5
      start_period: 30s

  dask-scheduler:
    <<: *image
    entrypoint: ["dask", "scheduler"]
    command: ["--host", "0.0.0.0", "--port", "8786", "--dashboard-address", ":8787"]
    ports:
      - "8786:8786"
      - "8787:8787"
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8787/health', timeout=2).status != 200)"]
      interval: 10s
      timeout: 3s
      retries: 5

  fge-worker:
    <<: *image
    entrypoint: ["dask", "worker"]
    command: ["tcp://dask-scheduler:8786", "--nthreads", "1", "--nworkers", "1", "--dashboard-address", ":8789"]
    depends_on:
      dask-scheduler:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8789/health', timeout=2).status != 200)"]
      interval: 15s
      timeout: 3s
      retries: 5

  sim:
    <<: *image
    command: ["sim", "run", "--server", "http://service:8000", "--out", "/data/study", "--objects", "40", "--screws", "10",
              "--task-trials", "20", "--scheduler", "tcp://dask-scheduler:8786"]
    volumes:
      - study-data:/data
    depends_on:
      service:
        condition: service_healthy
      fge-worker:
        condition: service_healthy
    profiles: ["study"]

volumes:
  service-data:
  study-data:
