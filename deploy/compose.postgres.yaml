# Two mocapnoised replicas sharing PostgreSQL (the queue and source of truth) and one data
# volume (uploaded recordings), behind nginx grpc_pass. Clients talk TLS to nginx on 443.
#   docker compose -f deploy/compose.postgres.yaml up -d
# The replicas are reachable only on the internal network, still with TLS and tokens (clients'
# bearer tokens pass through nginx). Their certificate needs the SAN "mocapnoised".
name: mocapnoise-replicas
x-replica: &replica
  image: mocapnoised:latest
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  depends_on:
    db: {condition: service_healthy}
  environment:
    MOCAPNOISED_DATA_DIR: /var/lib/mocapnoised
    MOCAPNOISED_STORE: postgres://mocapnoise@db:5432/mocapnoise
    MOCAPNOISED_MAX_CONNECTION_AGE_S: "900"
  command:
    - --listen=0.0.0.0:50051
    - --tls-cert=/run/secrets/tls_cert
    - --tls-key=/run/secrets/tls_key
    - --tokens=/run/secrets/tokens
    - --health-listen=0.0.0.0:8081
  volumes:
    - shared-recordings:/var/lib/mocapnoised
  secrets: [tls_cert, tls_key, tokens]
  networks: [internal]
  stop_grace_period: 30s
  restart: unless-stopped
services:
  db:
    image: postgres:15-bookworm
    environment:
      POSTGRES_USER: mocapnoise
      POSTGRES_DB: mocapnoise
      POSTGRES_HOST_AUTH_METHOD: trust   # internal network only; use a password secret otherwise
    volumes:
      - pg-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "mocapnoise"]
      interval: 5s
      retries: 10
    networks: [internal]
  mocapnoised-a: *replica
  mocapnoised-b: *replica
  nginx:
    image: nginx:1.22
    depends_on: [mocapnoised-a, mocapnoised-b]
    volumes:
      - ./nginx/mocapnoised.conf:/etc/nginx/nginx.conf:ro
    secrets: [tls_cert, tls_key, ca_cert]
    ports:
      - "443:443"
    networks: [internal, default]
volumes:
  pg-data: {}
  shared-recordings: {}
networks:
  internal:
    internal: true
secrets:
  tls_cert:
    file: ./secrets/server.pem
  tls_key:
    file: ./secrets/server.key
  tokens:
    file: ./secrets/tokens.json
  ca_cert:
    file: ./secrets/ca.pem
