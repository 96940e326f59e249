apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: mocapnoised-shared
  namespace: mocapnoise
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 200Gi
