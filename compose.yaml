# Scaling out on one host: `docker compose up --build`, then http://localhost:8000.
# Two app replicas behind nginx, analysis jobs on a Redis queue run by a worker, every
# process sharing one PostgreSQL. See docs/operations.md for the settings.
x-app: &app
  build: .
  image: machine-vibration
  environment: &env
    DATABASE_URL: postgresql+psycopg://mv:mv@db:5432/mv
    REDIS_URL: redis://redis:6379/0
    ALLOWED_HOSTS: localhost,127.0.0.1,app,proxy
    PUBLIC_URL: http://localhost:8000
    # while no key exists each replica prints its own one-time sign-in link (`docker
    # compose logs app`); every link of one start works (app.services.auth)
    ANALYSIS_WORKERS: "2"
    ANALYSIS_BLAS_THREADS: "1"
  depends_on:
    db: {condition: service_healthy}
    redis: {condition: service_healthy}
  restart: unless-stopped

services:
  app:
    <<: *app
    deploy:
      replicas: 2
    # the image's HEALTHCHECK, stated here for compose's depends_on
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request, sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4).status == 200 else 1)"]
      interval: 15s
      timeout: 5s
      start_period: 30s
      retries: 3

  worker:
    <<: *app
    command: ["python", "-m", "app.worker"]
    healthcheck:
      # the worker serves no HTTP: healthy while it reaches Redis
      test: ["CMD", "python", "-c", "import os, redis; redis.Redis.from_url(os.environ['REDIS_URL']).ping()"]
      interval: 15s
      timeout: 5s
      start_period: 30s
      retries: 3

  proxy:
    image: nginx:1.27-alpine
    ports: ["8000:8000"]
    configs:
      - source: nginx
        target: /etc/nginx/conf.d/default.conf
    depends_on:
      app: {condition: service_healthy}
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:8000/api/health"]
      interval: 15s
      timeout: 5s
      retries: 3
    restart: unless-stopped

  db:
    image: postgres:15
    environment:
      POSTGRES_USER: mv
      POSTGRES_PASSWORD: mv
      POSTGRES_DB: mv
    volumes: ["pgdata:/var/lib/postgresql/data"]
    healthcheck:
      # over TCP: on a fresh volume the image's init server answers on the Unix socket
      # only, so a socket check would pass before the apps can connect
      test: ["CMD-SHELL", "pg_isready -h 127.0.0.1 -U mv -d mv"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

  redis:
    image: redis:7
    # the append-only file on a volume: queued jobs survive a Redis restart
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec"]
    volumes: ["redisdata:/data"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

configs:
  nginx:
    # nginx resolves "app" to both replicas and spreads requests over them
    content: |
      # no key in the log: the access log names the path ($$uri) without its query, so a
      # sign-in link's key (/login?key=…) is never written, nor a Referer; /login's error
      # log (which would quote the request line) keeps only crit
      log_format nokeys '$$remote_addr - $$remote_user [$$time_local] '
                        '"$$request_method $$uri $$server_protocol" $$status $$body_bytes_sent '
                        '"$$http_user_agent" $$request_time';
      upstream app { server app:8000; }
      server {
        listen 8000;
        access_log /var/log/nginx/access.log nokeys;
        # the app's largest request is an upload (MAX_UPLOAD_BYTES, 64 MB): the app, not
        # nginx, refuses what is over it, in its error format
        client_max_body_size 64m;
        location / {
          proxy_pass http://app;
          proxy_set_header Host $$host;
          proxy_read_timeout 180s;
        }
        location = /login {
          error_log /var/log/nginx/error.log crit;
          proxy_pass http://app;
          proxy_set_header Host $$host;
        }
      }

volumes:
  pgdata:
  redisdata:
