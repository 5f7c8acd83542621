"""The HTTP interface (FastAPI on uvicorn)."""
