---
# The goniobias service, sharded: pod goniobias-K serves the channels whose stable hash maps to
# shard K of N (FNV-1a of channel_id, service/pool/channel_hash.h). K comes from the pod-index
# label the StatefulSet controller puts on every pod (Kubernetes >= 1.28) through the downward
# API; N is the replica count. Keep `replicas` and `--shard-count` equal: tests/deploy checks it.
# To scale: change both, apply; every pod restarts with the new N (channels move between shards).
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: goniobias
  labels:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/component: estimator
    app.kubernetes.io/part-of: goniobias
spec:
  serviceName: goniobias
  replicas: 3
  # Shards are independent: start and replace them all at once, not one after another.
  podManagementPolicy: Parallel
  updateStrategy:
    type: RollingUpdate
  selector:
    matchLabels:
      app.kubernetes.io/name: goniobias
      app.kubernetes.io/component: estimator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: goniobias
        app.kubernetes.io/component: estimator
        app.kubernetes.io/part-of: goniobias
    spec:
      automountServiceAccountToken: false
      enableServiceLinks: false
      # serve drains on SIGTERM (final estimates, final status, bounded wait for acks).
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: goniobias
              app.kubernetes.io/component: estimator
      containers:
        - name: goniobias
          image: goniobias:dev
          imagePullPolicy: IfNotPresent
          # The image's ENTRYPOINT is goniobias; $(VAR) is expanded by the kubelet, no shell.
          args:
            - serve
            - --config
            - /etc/goniobias/goniobias.json
            - --shard-index
            - $(SHARD_INDEX)
            - --shard-count
            - "3"
            - --service-name
            - $(POD_NAME)
            # SHARED ownership (the default): consumers need no ownership QoS. A standby per shard
            # is the overlay deploy/k8s-standby (kubectl apply -k deploy/k8s-standby): it patches
            # these args to EXCLUSIVE at strength 20 and adds StatefulSet goniobias-standby at 10;
            # its consumers must request EXCLUSIVE (docs/deploy.md "Standby pair").
          env:
            - name: SHARD_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.labels['apps.kubernetes.io/pod-index']
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: ROS_DISCOVERY_SERVER
              value: goniobias-discovery:11811
            - name: GONIOBIAS_QOS_FILE
              value: /etc/goniobias/qos.xml
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 30
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          # /readyz: 503 with a reason while the pod has no DDS peer (discovery server or
          # publisher), a worker stopped, queues are 90 % full, or it is draining; /healthz (the
          # liveness probe above) stays 200 then, since a restart would not help.
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          # Starting point; docs/deploy.md "Sizing" replaces it with figures from bench/.
          # pool.workers in the config (2) matches the CPU limit.
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 1Gi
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
            - name: config
              mountPath: /etc/goniobias
              readOnly: true
            - name: tmp
              mountPath: /tmp
            # The window checkpoint (checkpoint.dir): an emptyDir outlives the container, so a
            # container that crashed or was OOM-killed restarts from full windows; a rescheduled
            # pod starts empty (a volumeClaimTemplate would keep it across nodes).
            - name: state
              mountPath: /var/lib/goniobias
      volumes:
        - name: config
          configMap:
            name: goniobias-config
            items:
              - key: goniobias.json
                path: goniobias.json
              - key: qos.xml
                path: qos.xml
        - name: tmp
          emptyDir:
            sizeLimit: 16Mi
        # 4,096 channels x 256 samples x 41 B = 43 MB per checkpoint, and its .tmp while written.
        - name: state
          emptyDir:
            sizeLimit: 128Mi
---
# Headless: the StatefulSet's governing Service (stable DNS goniobias-K.goniobias per pod).
apiVersion: v1
kind: Service
metadata:
  name: goniobias
  labels:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/component: estimator
    app.kubernetes.io/part-of: goniobias
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/component: estimator
  ports:
    - name: http
      port: 8080
      targetPort: http
      protocol: TCP
---
# Metrics: Prometheus' annotation-based service-endpoints discovery scrapes every ready pod of
# this Service (one series set per shard); a Prometheus Operator would use a ServiceMonitor on
# the port name http-metrics instead.
apiVersion: v1
kind: Service
metadata:
  name: goniobias-metrics
  labels:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/component: estimator
    app.kubernetes.io/part-of: goniobias
  annotations:
    prometheus.io/scrape: "true"
    prometheus.io/port: "8080"
    prometheus.io/path: /metrics
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/component: estimator
  ports:
    - name: http-metrics
      port: 8080
      targetPort: http
      protocol: TCP
