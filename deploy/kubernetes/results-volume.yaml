# The volume every shard writes to and the merge reads; ReadWriteMany so that pods on
# different nodes share it (any RWX storage class: NFS, CephFS, a cloud file store).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: autolfd-results
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests: { storage: 1Gi }
