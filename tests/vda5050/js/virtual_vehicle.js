// vda-5050-lib's virtual vehicle (AgvController + VirtualAgvAdapter) on an MQTT broker.
//
// Usage: node virtual_vehicle.js BROKER_URL INTERFACE MANUFACTURER SERIAL X Y THETA MAP_ID
// TIME_LAPSE. The adapter is the library's own, extended with TowFleet's documented
// action types (dock, undock at nodes; followLane on edges), as the library's docs ask
// of a vehicle with custom actions. Prints one JSON line per state change it publishes;
// SIGTERM stops it gracefully (connection OFFLINE), SIGKILL leaves its last will.
"use strict";

const { AgvController, VirtualAgvAdapter, ActionStatus } = require("vda-5050-lib");

const [brokerUrl, interfaceName, manufacturer, serialNumber, x, y, theta, mapId, timeLapse] =
    process.argv.slice(2);

const timed = (type, scopes, seconds) => ({
    actionType: type,
    actionScopes: scopes,
    transitions: {
        ON_INIT: { next: ActionStatus.Running },
        ON_CANCEL: {},
        [ActionStatus.Running]: { durationTime: seconds, next: ActionStatus.Finished },
        [ActionStatus.Finished]: { resultDescription: () => `${type} finished` },
        [ActionStatus.Failed]: { errorDescription: () => `${type} failed` },
    },
});

class TowFleetVirtualAdapter extends VirtualAgvAdapter {
    get actionDefinitions() {
        // followLane is blocking NONE: per VDA 5050 the vehicle drives while it runs. The
        // library's AgvController starts traversing an edge only once its NONE actions have
        // ended (docs/vda5050.md, "Disagreements"), so here it ends at once.
        const followLane = {
            actionType: "followLane",
            actionScopes: "edge",
            transitions: {
                ON_INIT: { next: ActionStatus.Running },
                ON_TERMINATE: { next: ActionStatus.Finished },
                [ActionStatus.Running]: { durationTime: 0.01, next: ActionStatus.Finished },
                [ActionStatus.Finished]: { resultDescription: () => "lane followed" },
                [ActionStatus.Failed]: { errorDescription: () => "lane lost" },
            },
        };
        return [...super.actionDefinitions, timed("dock", "node", 2), timed("undock", "node", 2),
            followLane];
    }
}

async function main() {
    const controller = new AgvController(
        { manufacturer, serialNumber },
        { interfaceName, transport: { brokerUrl, heartbeat: 2 }, vdaVersion: "2.0.0" },
        { agvAdapterType: TowFleetVirtualAdapter, publishStateInterval: 1000,
          publishVisualizationInterval: 200 },
        { initialPosition: { x: Number(x), y: Number(y), theta: Number(theta), mapId,
                             lastNodeId: "start" },
          vehicleSpeed: 1.0, timeLapse: Number(timeLapse) },
    );
    await controller.start();
    console.log(JSON.stringify({ event: "started", serialNumber }));
    const stop = async () => {
        await controller.stop();
        console.log(JSON.stringify({ event: "stopped" }));
        process.exit(0);
    };
    process.on("SIGTERM", stop);
    process.on("SIGINT", stop);
}

main().catch((err) => {
    console.error(err);
    process.exit(1);
});
