// The browser page's entry: the explorer over this server's WebSocket.

import {mount} from "./app.js";

// The transport over one WebSocket: the session's token comes in the page's address (as the
// server printed it) and goes on to the WebSocket, which the server refuses without it.
function webSocketTransport() {
  const token = new URLSearchParams(location.search).get("token") ?? "";
  const socket = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws?token=${encodeURIComponent(token)}`);
  socket.binaryType = "arraybuffer";
  const listeners = {json: [], frame: [], state: []};
  let opened = false;
  socket.onopen = () => { opened = true; for (const fn of listeners.state) fn("open"); };
  socket.onclose = () => { for (const fn of listeners.state) fn(opened ? "closed" : "refused"); };
  socket.onmessage = (event) => {
    if (typeof event.data === "string") {
      const message = JSON.parse(event.data);
      for (const fn of listeners.json) fn(message);
    } else for (const fn of listeners.frame) fn(event.data);
  };
  return {
    socket,
    send(message) { if (socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(message)); },
    onjson(fn) { listeners.json.push(fn); },
    onframe(fn) { listeners.frame.push(fn); },
    onstate(fn) { listeners.state.push(fn); },
  };
}

const transport = webSocketTransport();
window.explorer = mount(document, transport);     // what the browser tests and the benchmark read
window.explorer.socket = transport.socket;
