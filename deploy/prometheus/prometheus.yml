# A Prometheus scrape of one mocapnoised with the room-check rules. mocapnoised serves /metrics
# on --admin-listen (9464 in deploy/compose.yaml and deploy/k8s); point the target at it.
global:
  scrape_interval: 30s
  evaluation_interval: 30s
rule_files:
  - mocapnoise.rules.yml
scrape_configs:
  - job_name: mocapnoise
    metrics_path: /metrics
    # When mocapnoised has --admin-token-file (required off loopback), send its token:
    # authorization:
    #   credentials_file: /etc/prometheus/mocapnoise-metrics.token
    static_configs:
      - targets: ["127.0.0.1:9464"]
