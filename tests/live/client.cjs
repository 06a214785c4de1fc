// A live-view client for tests/live: Foxglove's own protocol library (@foxglove/ws-protocol) over `ws`.
//
//   node client.cjs URL SUBPROTOCOL TOPIC[,TOPIC...] COUNT [TIMEOUT_S]
//
// Connects offering SUBPROTOCOL only, subscribes to each TOPIC once it is advertised, and prints one
// JSON object a line on stdout: {"event": "open", "protocol"}, {"event": "serverInfo", ...},
// {"event": "advertise", "channels"}, {"event": "time", "timeNs"}, {"event": "message", "topic",
// "logTimeNs", "data"} (data: the payload as text). Exits 0 once COUNT messages of every topic have
// come, 1 on an error, a close before that, or the timeout.
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const [url, subprotocol, topicList, countText, timeoutText] = process.argv.slice(2);
if (!url || !subprotocol || !topicList || !countText) {
  console.error("usage: node client.cjs URL SUBPROTOCOL TOPIC[,TOPIC...] COUNT [TIMEOUT_S]");
  process.exit(2);
}
const wanted = new Set(topicList.split(","));
const count = Number(countText);
const received = new Map([...wanted].map((t) => [t, 0]));
const topicOfSubscription = new Map();
const decoder = new TextDecoder();
const out = (obj) => process.stdout.write(JSON.stringify(obj) + "\n");
const fail = (why) => {
  console.error(`client: ${why}`);
  process.exit(1);
};

const timer = setTimeout(() => fail(`timed out; received ${JSON.stringify([...received])}`),
  1000 * Number(timeoutText ?? 60));
const ws = new WebSocket(url, [subprotocol]);
ws.on("unexpected-response", (_req, res) => fail(`handshake refused: HTTP ${res.statusCode}`));
ws.on("open", () => out({ event: "open", protocol: ws.protocol }));
const client = new FoxgloveClient({ ws });

client.on("error", (err) => fail(`error: ${err.message ?? err}`));
client.on("close", (ev) => fail(`closed (code ${ev.code}) before ${count} message(s) of each topic`));
client.on("serverInfo", (info) => out({ event: "serverInfo", ...info }));
client.on("time", (ev) => out({ event: "time", timeNs: ev.timestamp.toString() }));
client.on("advertise", (channels) => {
  out({ event: "advertise", channels });
  for (const ch of channels) {
    if (wanted.has(ch.topic) && ![...topicOfSubscription.values()].includes(ch.topic)) {
      topicOfSubscription.set(client.subscribe(ch.id), ch.topic);
    }
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const topic = topicOfSubscription.get(subscriptionId);
  if (topic === undefined || received.get(topic) >= count) return;
  received.set(topic, received.get(topic) + 1);
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  out({ event: "message", topic, logTimeNs: timestamp.toString(), data: decoder.decode(bytes) });
  if ([...received.values()].every((n) => n >= count)) {
    clearTimeout(timer);
    ws.close();
    process.stdout.write("", () => process.exit(0));
  }
});
