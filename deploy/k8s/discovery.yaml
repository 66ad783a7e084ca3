---
# Fast DDS discovery server (server id 0, UDP 11811), the one DDS peer every goniobias pod,
# simulator and sensor client is pointed at (ROS_DISCOVERY_SERVER=goniobias-discovery:11811):
# clusters rarely route multicast, so SIMPLE discovery does not work across pods.
# Same image as the service: fast-discovery-server comes with Debian's fastdds-tools.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: goniobias-discovery
  labels:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/component: discovery-server
    app.kubernetes.io/part-of: goniobias
spec:
  replicas: 1
  # Never two servers with the same id (same GUID prefix) at once: old pod first, then the new.
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: goniobias
      app.kubernetes.io/component: discovery-server
  template:
    metadata:
      labels:
        app.kubernetes.io/name: goniobias
        app.kubernetes.io/component: discovery-server
        app.kubernetes.io/part-of: goniobias
    spec:
      automountServiceAccountToken: false
      enableServiceLinks: false
      terminationGracePeriodSeconds: 10
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: discovery
          image: goniobias:dev
          imagePullPolicy: IfNotPresent
          # The binary behind `fastdds discovery` (the Python wrapper does not forward signals).
          command: ["fast-discovery-server"]
          args: ["-i", "0", "-l", "0.0.0.0", "-p", "11811"]
          ports:
            - name: discovery
              containerPort: 11811
              protocol: UDP
          lifecycle:
            preStop:
              # fast-discovery-server handles SIGINT only; SIGTERM to PID 1 would be ignored
              # until the grace period ends.
              exec:
                command: ["/bin/sh", "-c", "kill -INT 1"]
          # UDP cannot be probed by the kubelet: ready and live while port 11811 (hex 2E23) is bound.
          readinessProbe:
            exec:
              command: ["/bin/bash", "-c", "grep -qsi ':2E23 ' /proc/net/udp /proc/net/udp6"]
            periodSeconds: 5
            timeoutSeconds: 2
          livenessProbe:
            exec:
              command: ["/bin/bash", "-c", "grep -qsi ':2E23 ' /proc/net/udp /proc/net/udp6"]
            initialDelaySeconds: 5
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          resources:
            requests:
              cpu: 100m
              memory: 64Mi
            limits:
              cpu: 500m
              memory: 256Mi
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
            seccompProfile:
              type: RuntimeDefault
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir:
            sizeLimit: 16Mi
---
# A ClusterIP, not headless: its address never changes when the server pod is replaced, and Fast
# DDS resolves ROS_DISCOVERY_SERVER once, when a participant starts.
apiVersion: v1
kind: Service
metadata:
  name: goniobias-discovery
  labels:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/component: discovery-server
    app.kubernetes.io/part-of: goniobias
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/component: discovery-server
  ports:
    - name: discovery
      port: 11811
      targetPort: discovery
      protocol: UDP
