# One replica with a persistent volume: the job store is a single SQLite file.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: slidewave
spec:
  serviceName: slidewave
  replicas: 1
  selector:
    matchLabels: {app: slidewave}
  template:
    metadata:
      labels: {app: slidewave}
    spec:
      terminationGracePeriodSeconds: 60
      containers:
        - name: server
          image: slidewave:latest
          args: ["--listen", "0.0.0.0:50051", "--tokens", "/etc/slidewave/tokens"]
          # The jobs' threads follow the CPU limit: a CPU quota does not change the cores
          # the process sees (a 64-core node shows 64), and the server takes
          # OMP_NUM_THREADS as its limit (docs/service.md).
          resources:
            requests: {cpu: "2", memory: 4Gi}
            limits: {cpu: "2", memory: 8Gi}
          env:
            - name: OMP_NUM_THREADS
              valueFrom:
                resourceFieldRef: {resource: limits.cpu, divisor: "1"}
          ports:
            - {name: grpc, containerPort: 50051}
          readinessProbe:
            grpc: {port: 50051}
          livenessProbe:
            grpc: {port: 50051}
            initialDelaySeconds: 10
          volumeMounts:
            - {name: data, mountPath: /var/lib/slidewave}
            - {name: tokens, mountPath: /etc/slidewave, readOnly: true}
      volumes:
        - name: tokens
          secret: {secretName: slidewave-tokens}
  volumeClaimTemplates:
    - metadata: {name: data}
      spec:
        accessModes: [ReadWriteOnce]
        resources: {requests: {storage: 50Gi}}
---
apiVersion: v1
kind: Service
metadata:
  name: slidewave
spec:
  selector: {app: slidewave}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
