# One image for every role of the pool: `samara serve` (API + coordinator + dashboard) and
# `samara worker`. The CPU wheels of torch and taichi come from PyPI like every dependency.
FROM python:3.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    SAMARA_DATA_DIR=/data

RUN apt-get update \
 && apt-get install -y --no-install-recommends build-essential libgl1 libglib2.0-0 curl \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /app
# Dependencies first, so that a code change does not reinstall them.
COPY pyproject.toml README.md ./
RUN mkdir -p shared services worker api cli \
 && touch shared/__init__.py services/__init__.py worker/__init__.py api/__init__.py cli/__init__.py \
 && pip install --upgrade pip \
 && pip install -e . \
 && rm -rf shared services worker api cli

COPY alembic.ini ./
COPY alembic ./alembic
COPY shared ./shared
COPY services ./services
COPY worker ./worker
COPY api ./api
COPY cli ./cli
COPY examples ./examples

RUN useradd --create-home --uid 1000 samara && mkdir -p /data && chown samara /data
USER samara
VOLUME ["/data"]
EXPOSE 8000

HEALTHCHECK --interval=15s --timeout=5s --start-period=30s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8000/healthz || exit 1

CMD ["samara", "serve", "--host", "0.0.0.0", "--port", "8000"]
