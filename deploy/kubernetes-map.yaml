# A response map on Kubernetes: an Indexed Job computes one shard per completion index
# (`--shard auto/N` reads JOB_COMPLETION_INDEX), then a Job merges them. Both mount one
# ReadWriteMany volume (`ridemap-work`) for the shards and the result.
#
#   kubectl apply -f deploy/kubernetes-map.yaml -l step=shards  # the shards
#   kubectl wait --for=condition=complete job/ridemap-shards --timeout=2h
#   kubectl apply -f deploy/kubernetes-map.yaml -l step=merge   # the merge (below), after
#
# Set the image to one with the `ridemap` binary (`cargo build --release -p ridemap`), N in
# both `completions`/`parallelism` and the `--shard auto/N` argument. A pod that is evicted
# is retried by the Job and resumes from its checkpoints (`--resume`).
apiVersion: batch/v1
kind: Job
metadata:
  name: ridemap-shards
  labels: { step: shards }
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 16
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: shard
          image: ridemap:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              ridemap map --threads 2 --shard auto/8
              --out /work/shard-$(JOB_COMPLETION_INDEX) --force --resume
          resources:
            requests: { cpu: "2", memory: 4Gi }
            limits: { memory: 4Gi }
          volumeMounts:
            - { name: work, mountPath: /work }
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: ridemap-work }
---
# The merge, applied once every shard has completed: it refuses an incomplete or mixed set
# of shards, and writes the same products as one run.
apiVersion: batch/v1
kind: Job
metadata:
  name: ridemap-merge
  labels: { step: merge }
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: merge
          image: ridemap:latest
          command: ["/bin/sh", "-c"]
          args: ["ridemap merge /work/shard-* --out /work/ridemap-out --force"]
          volumeMounts:
            - { name: work, mountPath: /work }
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: ridemap-work }
