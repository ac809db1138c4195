// vda-5050-lib's master control drives a TowFleet agent: one order, then instant actions.
//
// Usage: node master_control.js BROKER_URL INTERFACE MANUFACTURER SERIAL SCENARIO_JSON
// SCENARIO_JSON: {"mapId": ..., "nodes": [{"nodeId", "x", "y", "theta"?, "action"?}, ...]}
// The order uses only the standard's own vocabulary (pick / drop at nodes), as a third-party
// master control would. While it runs: startPause, then stopPause; after it: stateRequest
// and factsheetRequest. Every state the vehicle publishes is also checked with the library's
// own validator. With scenario.horizonFrom the order comes in two parts (see order()).
// Prints one JSON line per event and a final {"summary": ...} line.
"use strict";

const mqtt = require("mqtt");
const { MasterController, BlockingType, Topic } = require("vda-5050-lib");

const [brokerUrl, interfaceName, manufacturer, serialNumber, scenarioJson] = process.argv.slice(2);
const scenario = JSON.parse(scenarioJson);
const agvId = { manufacturer, serialNumber };
const say = (obj) => console.log(JSON.stringify(obj));
const summary = { traversed: [], actions: {}, instant: {}, processed: null, baseProcessed: null, statesValid: 0,
                  statesInvalid: [], factsheets: 0 };

// scenario.horizonFrom = k: the order releases nodes 0 .. k - 1 (the base) and holds the rest
// back (the horizon); once the base is processed, an order update (orderUpdateId 1) begins
// at node k - 1, the base's last node, and releases the rest, as the standard's stitching has it.
function order(orderId, released = Infinity) {
    const nodes = scenario.nodes.map((n, i) => ({
        nodeId: n.nodeId, sequenceId: 2 * i, released: i < released,
        nodePosition: { x: n.x, y: n.y, mapId: scenario.mapId, ...(n.theta !== undefined ? { theta: n.theta } : {}) },
        actions: n.action ? [{ actionId: `${n.action}-${i}`, actionType: n.action, blockingType: BlockingType.Hard }] : [],
    }));
    const edges = nodes.slice(1).map((n, i) => ({
        edgeId: `e${i}`, sequenceId: 2 * i + 1, released: i + 1 < released,
        startNodeId: nodes[i].nodeId, endNodeId: n.nodeId, actions: [],
    }));
    return { orderId, orderUpdateId: 0, nodes, edges };
}

function update(orderId) {
    const k = scenario.horizonFrom - 1;
    const whole = order(orderId);
    const nodes = whole.nodes.slice(k);
    nodes[0] = { ...nodes[0], actions: [] }; // its actions came with the base already
    return { orderId, orderUpdateId: 1, nodes, edges: whole.edges.slice(k) };
}

function instant(mc, type) {
    return new Promise((resolve) => {
        mc.initiateInstantActions(agvId, {
            instantActions: [{ actionId: mc.createUuid(), actionType: type, blockingType: BlockingType.Hard }],
        }, {
            onActionStateChanged: (s, err) => {
                say({ event: "instant", type, status: s.actionStatus, error: err ? String(err) : null });
                if (s.actionStatus === "FINISHED" || s.actionStatus === "FAILED") {
                    summary.instant[type] = s.actionStatus;
                    resolve();
                }
            },
            onActionError: (err) => { summary.instant[type] = `ERROR ${err.errorDescription}`; resolve(); },
        });
    });
}

async function main() {
    const mc = new MasterController({ interfaceName, transport: { brokerUrl }, vdaVersion: "2.0.0" });
    await mc.start();
    const raw = mqtt.connect(brokerUrl);
    let online;
    const vehicleOnline = new Promise((resolve) => { online = resolve; });
    raw.on("message", (topic, payload) => {
        if (topic.endsWith("/connection") && payload.length &&
            JSON.parse(payload.toString()).connectionState === "ONLINE") { online(); }
        if (topic.endsWith("/factsheet") && payload.length) { summary.factsheets += 1; return; }
        if (!topic.endsWith("/state")) return;
        try {
            mc.validateTopicObject(Topic.State, JSON.parse(payload.toString()), "2.0.0");
            summary.statesValid += 1;
        } catch (err) {
            summary.statesInvalid.push(String(err).slice(0, 300));
        }
    });
    await new Promise((r) => raw.subscribe(`${interfaceName}/v2/${manufacturer}/${serialNumber}/#`, r));
    await vehicleOnline; // an order is not retained: send it once the vehicle listens
    say({ event: "online" });
    const orderId = mc.createUuid();
    const horizon = scenario.horizonFrom !== undefined;
    const processed = new Promise((resolve) => {
        const handlers = {
            onOrderProcessed: (err, byCancelation, active, { state }) => {
                if (horizon && active && !summary.baseProcessed && !err) {
                    // the base is done and the vehicle waits at its end for the update
                    summary.baseProcessed = { lastNodeId: state.lastNodeId, driving: state.driving,
                                              horizon: state.nodeStates.map((n) => [n.nodeId, n.released]) };
                    say({ event: "base processed", ...summary.baseProcessed });
                    setTimeout(() => mc.assignOrder(agvId, update(orderId), handlers), 1000);
                    return;
                }
                summary.processed = { error: err ? String(err) : null, byCancelation, active };
                say({ event: "processed", ...summary.processed });
                resolve();
            },
            onNodeTraversed: (node) => { summary.traversed.push(node.nodeId); say({ event: "node", nodeId: node.nodeId }); },
            onActionStateChanged: (s, err) => {
                summary.actions[s.actionId] = s.actionStatus;
                say({ event: "action", actionId: s.actionId, status: s.actionStatus, error: err ? String(err) : null });
            },
        };
        mc.assignOrder(agvId, order(orderId, horizon ? scenario.horizonFrom : Infinity), handlers);
    });
    await new Promise((r) => setTimeout(r, 1500));
    await instant(mc, "startPause");
    await new Promise((r) => setTimeout(r, 1500));
    await instant(mc, "stopPause");
    await processed;
    await instant(mc, "stateRequest");
    await instant(mc, "factsheetRequest");
    await new Promise((r) => setTimeout(r, 500));
    say({ summary });
    raw.end();
    await mc.stop();
    process.exit(0);
}

main().catch((err) => { console.error(err); process.exit(1); });
