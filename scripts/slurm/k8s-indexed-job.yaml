# A sharded sweep as a Kubernetes Indexed Job: pod I of N runs shard I/N, the same split as
# scripts/slurm/sweep.sbatch's array task I of N. See scripts/slurm/README.md.
#
#   kubectl apply -f scripts/slurm/k8s-indexed-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/flatbtf-table1
#   then run `experiments merge experiments/table1.toml --scale paper --out /results/table1`
#   in a pod (or on a machine) that mounts the same volume.
#
# Edit: the image (one holding the experiments binary and the repository's experiments/ and
# data), N (spec.completions AND the COMPLETIONS variable: Kubernetes does not tell a pod the
# completion count), the experiment, and the volume. All pods write into one job store, so the
# volume must be ReadWriteMany (NFS, CephFS, ...); shards may share the output directory.
apiVersion: batch/v1
kind: Job
metadata:
  name: flatbtf-table1
spec:
  completionMode: Indexed   # each pod gets JOB_COMPLETION_INDEX = 0 .. completions-1
  completions: 8            # N shards; keep equal to COMPLETIONS below
  parallelism: 4            # pods running at once
  backoffLimit: 16          # pod retries, over all shards together
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.org/flatbtf:latest
          workingDir: /work/flatbtf   # the repository checkout inside the image
          env:
            - name: COMPLETIONS
              value: "8"
            - name: THREADS
              value: "4"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec experiments run experiments/table1.toml --scale paper
              --shard "$JOB_COMPLETION_INDEX/$COMPLETIONS"
              --out /results/table1 --threads "$THREADS"
          resources:
            requests:
              cpu: "4"            # match THREADS
              memory: 8Gi
            limits:
              cpu: "4"
              memory: 8Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: flatbtf-results   # a ReadWriteMany claim
