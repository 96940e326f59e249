apiVersion: apps/v1
kind: Deployment
metadata:
  name: mocapnoised
  namespace: mocapnoise
spec:
  replicas: 2
  strategy:
    $patch: replace
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    spec:
      containers:
        - name: mocapnoised
          env:
            - name: MOCAPNOISED_STORE
              valueFrom:
                secretKeyRef: {name: mocapnoised-secret, key: postgres-uri}
            # Clients re-resolve and rebalance across replicas every 15 minutes.
            - name: MOCAPNOISED_MAX_CONNECTION_AGE_S
              value: "900"
            - name: MOCAPNOISED_LEASE_S
              value: "30"
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: mocapnoised-shared}
