apiVersion: v1
kind: ConfigMap
metadata:
  name: mocapnoised-config
data:
  mocapnoised.json: |
    {
      "listen": "0.0.0.0:50051",
      "data_dir": "/var/lib/mocapnoised",
      "tls_cert": "/etc/mocapnoised/secret/tls.crt",
      "tls_key": "/etc/mocapnoised/secret/tls.key",
      "tokens": "/etc/mocapnoised/secret/tokens.json",
      "admin_listen": "0.0.0.0:9464",
      "admin_token_file": "/etc/mocapnoised/secret/metrics.token",
      "health_listen": "0.0.0.0:8081",
      "web_listen": "0.0.0.0:8443",
      "workers": 0
    }
