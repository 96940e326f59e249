# One mocapnoised with its data on a named volume. TLS material and the token file are
# secrets; the gRPC port is published on 127.0.0.1 only (change deliberately).
#   docker compose -f deploy/compose.yaml up -d
name: mocapnoise
services:
  mocapnoised:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    image: mocapnoised:latest
    command:
      - --listen=0.0.0.0:50051
      - --tls-cert=/run/secrets/tls_cert
      - --tls-key=/run/secrets/tls_key
      - --tokens=/run/secrets/tokens
      - --admin-listen=0.0.0.0:9464
      # /metrics needs Authorization: Bearer <this file's token> (openssl rand -hex 32).
      - --admin-token-file=/run/secrets/metrics_token
      - --web-listen=0.0.0.0:8443
    environment:
      MOCAPNOISED_DATA_DIR: /var/lib/mocapnoised
      MOCAPNOISED_WORKERS: "0"
    volumes:
      - mocapnoise-data:/var/lib/mocapnoised
    secrets: [tls_cert, tls_key, tokens, metrics_token]
    ports:
      - "127.0.0.1:50051:50051"
      - "127.0.0.1:9464:9464"
      - "127.0.0.1:8443:8443"  # the web interface (HTTPS): https://127.0.0.1:8443/
    stop_grace_period: 30s
    healthcheck:
      # The image's own check talks plaintext to 127.0.0.1; with TLS on every address, ask
      # the admin port instead.
      test: ["CMD", "/usr/bin/env", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/9464 && printf 'GET /readyz HTTP/1.0\\r\\n\\r\\n' >&3 && grep -q ' 200 ' <&3"]
      interval: 30s
      timeout: 5s
      retries: 3
    restart: unless-stopped
volumes:
  mocapnoise-data: {}
secrets:
  tls_cert:
    file: ./secrets/server.pem
  tls_key:
    file: ./secrets/server.key
  tokens:
    file: ./secrets/tokens.json
  metrics_token:
    file: ./secrets/metrics.token
