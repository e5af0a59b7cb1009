# Machine vibration service: uvicorn on port 8000, SQLite database on the /data volume
# (or DATABASE_URL=postgresql+psycopg://…, see compose.yaml). Dependencies from the lock
# file: every version pinned and hash-checked, so two builds install the same thing.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    DATABASE_URL=sqlite:////data/machines.db

RUN useradd --create-home --uid 10001 app && mkdir /data && chown app:app /data
WORKDIR /srv

# dependencies first (from the lock), so code edits do not reinstall them
COPY requirements.lock ./
RUN pip install --require-hashes -r requirements.lock
# the project runs from /srv (uvicorn and `python -m app.…` import it from the working
# directory): nothing to build, no unpinned build tools
COPY alembic.ini ./
COPY migrations ./migrations
COPY static ./static
COPY app ./app

USER app
VOLUME ["/data"]
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD python -c "import urllib.request, sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4).status == 200 else 1)"
# no "server: uvicorn" header; the access log redacts key=… (app/logs.py, on import)
CMD ["uvicorn", "app.main:app", "--host", "0.0.0.0", "--port", "8000", "--no-server-header"]
