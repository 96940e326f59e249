# SQLite in WAL mode needs a local, single-writer volume (ReadWriteOnce; never NFS).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: mocapnoised-data
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests:
      storage: 50Gi
