# The whole pool on one Docker host: Redis (queues), Postgres (store), the API with the
# coordinator and the dashboard, and CPU workers: one worker container runs one worker process
# per core it may use (`samara worker --processes N` to say otherwise), each job on one thread,
# so give each container its own cores (`cpuset`) before scaling it on one host;
# `samara token create` runs in the api container.
#
# The API and the workers share no volume, as on separate machines: a worker starts with an
# empty data dir and no library folder, and fetches each library a job names by its content
# hash from the store, checks it and caches it in its own /data (docs/service.md, "A pool
# over several machines"). Libraries reach the coordinator by `samara library push DIR --api
# http://localhost:8000 --token T`, or as folders in its own volume `api-libraries`
# (/libraries), which tasks may name.
name: samara

x-samara-env: &samara-env
  SAMARA_DATABASE_URL: postgresql+psycopg://samara:samara@postgres:5432/samara
  SAMARA_REDIS_URL: redis://redis:6379/0
  SAMARA_DATA_DIR: /data
  SAMARA_EXECUTOR: rq

services:
  redis:
    image: redis:7-alpine
    command: ["redis-server", "--save", "", "--appendonly", "no"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  postgres:
    image: postgres:16-alpine
    environment:
      POSTGRES_USER: samara
      POSTGRES_PASSWORD: samara
      POSTGRES_DB: samara
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U samara -d samara"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  api:
    build: .
    image: samara:latest
    command: ["samara", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      <<: *samara-env
      SAMARA_LIBRARY_DIRS: '["/libraries"]'
    ports:
      - "8000:8000"
    volumes:
      - api-data:/data
      - api-libraries:/libraries
    depends_on:
      redis:
        condition: service_healthy
      postgres:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8000/healthz"]
      interval: 15s
      timeout: 5s
      start_period: 30s
      retries: 3
    restart: unless-stopped

  worker:
    image: samara:latest
    command: ["samara", "worker", "--queues", "cpu", "--arch", "cpu"]
    environment:
      <<: *samara-env
      SAMARA_LIBRARY_DIRS: "[]"
    # no volumes: /data is the container's own (the image's anonymous volume), its library
    # cache filled from the store
    depends_on:
      api:
        condition: service_healthy
    healthcheck:  # the image's check is the API's; a worker is healthy while its process lives
      test: ["CMD", "python", "-c", "import os; os.kill(1, 0)"]
      interval: 30s
      timeout: 5s
      retries: 3
    deploy:
      replicas: 1
    # SIGTERM: each worker process finishes its job (or hands it back after the grace period).
    stop_grace_period: 40s
    restart: unless-stopped

volumes:
  pgdata:
  api-data:
  api-libraries:
