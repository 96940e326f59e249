# Not part of the kustomization: create the real Secret from your files, e.g.
#   kubectl -n mocapnoise create secret generic mocapnoised-secret \
#     --from-file=tls.crt=server.pem --from-file=tls.key=server.key \
#     --from-file=tokens.json=tokens.json --from-file=metrics.token=metrics.token
# (metrics.token: the bearer token /metrics requires, e.g. openssl rand -hex 32 > metrics.token)
apiVersion: v1
kind: Secret
metadata:
  name: mocapnoised-secret
  namespace: mocapnoise
type: Opaque
stringData:
  tokens.json: |
    {"tokens": [{"name": "example", "room": "room-a", "roles": ["submit", "read"],
                 "sha256": "0000000000000000000000000000000000000000000000000000000000000000"}]}
  metrics.token: "replace-with-openssl-rand-hex-32"
