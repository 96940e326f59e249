# Several replicas sharing PostgreSQL: kubectl apply -k deploy/k8s/replicas
# PostgreSQL runs outside this kustomization (a managed service or your StatefulSet); the
# ExternalName Service "postgres" points at it. Uploaded recordings live on a ReadWriteMany
# volume that every replica mounts (the trade-off: a shared file system instead of bytes in
# the database; SQLite is not used here, so no WAL-on-NFS concern).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ../
  - postgres-service.yaml
  - shared-pvc.yaml
patches:
  - path: deployment-patch.yaml
