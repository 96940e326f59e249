apiVersion: v1
kind: Service
metadata:
  name: postgres
  namespace: mocapnoise
spec:
  type: ExternalName
  externalName: postgres.database.svc.cluster.local
