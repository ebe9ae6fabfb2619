// mocapclass report: plays a take's canonical joints on a canvas beside its recognized segments.
// No library: a perspective projection of the joints, lines for the bones, a ground grid.
(function () {
  "use strict";
  var data = JSON.parse(document.getElementById("report-data").textContent);
  var raw = atob(data.positions);
  var bytes = new Uint8Array(raw.length);
  for (var i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  var ints = new Int16Array(bytes.buffer);
  var J = data.joints.length;
  var samples = Math.max(1, ints.length / (3 * J));
  var pos = new Float32Array(ints.length);
  var ground = Infinity, low = Infinity, high = -Infinity;
  for (i = 0; i < ints.length; i++) {
    pos[i] = ints[i] * data.scale;
    if (i % 3 === 1) ground = Math.min(ground, pos[i]);
  }
  for (var j = 0; j < J; j++) { low = Math.min(low, pos[3 * j + 1]); high = Math.max(high, pos[3 * j + 1]); }
  var size = Math.max(high - low, 1e-6);  // the body's height in the first frame
  var hips = Math.max(0, data.joints.indexOf("hips"));

  var canvas = document.getElementById("view");
  var ctx = canvas.getContext("2d");
  var status = document.getElementById("status");
  var button = document.getElementById("play");
  var svg = document.querySelector("#timeline svg");
  var NS = "http://www.w3.org/2000/svg";
  var cursor = document.createElementNS(NS, "line");
  cursor.setAttribute("id", "cursor");
  cursor.setAttribute("stroke", "#000000");
  cursor.setAttribute("stroke-width", "2");
  cursor.setAttribute("y1", "30");
  cursor.setAttribute("y2", svg.getAttribute("height"));
  svg.appendChild(cursor);

  var first = data.first_frame, last = data.first_frame + data.frames - 1;
  var frame = first, playing = false, playStart = 0, playFrom = first;
  var yaw = 0.7, pitch = 0.3, distance = 2.4 * size;
  var starts = data.segments.filter(function (s) { return s["class"].indexOf("/") < 0; })
    .map(function (s) { return s.start_frame; }).sort(function (a, b) { return a - b; });

  function classAt(f) {  // the most nested class of each segment holding frame f ("walk + bye" on two body parts), else "unknown"
    var held = [];
    data.segments.forEach(function (s) {
      if (f >= s.start_frame && f <= s.end_frame && held.indexOf(s["class"]) < 0) held.push(s["class"]);
    });
    var found = held.filter(function (c) {
      return !held.some(function (other) { return other.indexOf(c + "/") === 0; });
    });
    return found.length ? found.join(" + ") : "unknown";
  }

  function point(k, j) {
    var o = (k * J + j) * 3;
    return [pos[o], pos[o + 1], pos[o + 2]];
  }

  function project(p, target) {
    var x = p[0] - target[0], y = p[1] - target[1], z = p[2] - target[2];
    var cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
    var x1 = cy * x - sy * z, z1 = sy * x + cy * z;
    var y2 = cp * y - sp * z1, z2 = sp * y + cp * z1;
    var depth = distance - z2;
    if (depth < 0.05 * size) return null;
    var focal = 1.1 * canvas.height / depth;
    return [canvas.width / 2 + x1 * focal, canvas.height * 0.55 - y2 * focal];
  }

  function line(a, b, colour, width) {
    if (!a || !b) return;
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.beginPath();
    ctx.moveTo(a[0], a[1]);
    ctx.lineTo(b[0], b[1]);
    ctx.stroke();
  }

  function draw() {
    var k = Math.min(samples - 1, Math.max(0, Math.round((frame - first) / data.step)));
    var target = point(k, hips);
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    var spacing = size / 2, reach = 12;
    var cx = Math.round(target[0] / spacing) * spacing, cz = Math.round(target[2] / spacing) * spacing;
    for (var n = -reach; n <= reach; n++) {  // the ground grid around the pelvis, in pieces: those behind the camera left out
      for (var m = -reach; m < reach; m++) {
        line(project([cx + n * spacing, ground, cz + m * spacing], target),
             project([cx + n * spacing, ground, cz + (m + 1) * spacing], target), "#dddddd", 1);
        line(project([cx + m * spacing, ground, cz + n * spacing], target),
             project([cx + (m + 1) * spacing, ground, cz + n * spacing], target), "#dddddd", 1);
      }
    }
    var cls = classAt(frame);
    var colour = data.colours[cls.split("/")[0]] || "#555555";
    var points = [];
    for (var j = 0; j < J; j++) points.push(project(point(k, j), target));
    data.bones.forEach(function (bone) { line(points[bone[0]], points[bone[1]], colour, 4); });
    ctx.fillStyle = "#222222";
    points.forEach(function (p) {
      if (p) { ctx.beginPath(); ctx.arc(p[0], p[1], 3, 0, 2 * Math.PI); ctx.fill(); }
    });
    var seconds = frame / data.fps;
    status.textContent = "frame " + frame + " \u00b7 " + seconds.toFixed(2) + " s \u00b7 " + cls;
    document.body.dataset.frame = String(frame);
    document.body.dataset.cls = cls;
    var t = data.timeline;
    var x = t.left + t.width * (seconds - t.start_s) / t.duration_s;
    cursor.setAttribute("x1", x.toFixed(1));
    cursor.setAttribute("x2", x.toFixed(1));
  }

  function seek(f) {
    frame = Math.min(last, Math.max(first, Math.round(f)));
    if (playing) { playFrom = frame; playStart = performance.now(); }
    draw();
  }

  function play(on) {
    if (on && frame >= last) frame = first;  // from the start again
    playing = Boolean(on);
    playFrom = frame;
    playStart = performance.now();
    button.textContent = playing ? "Pause" : "Play";
    if (playing) requestAnimationFrame(tick);
  }

  function tick(now) {
    if (!playing) return;
    var f = playFrom + Math.floor((now - playStart) / 1000 * data.fps);
    if (f >= last) { frame = last; play(false); } else { frame = f; }
    draw();
    if (playing) requestAnimationFrame(tick);
  }

  button.addEventListener("click", function () { play(!playing); });
  document.addEventListener("keydown", function (event) {
    var second = Math.max(1, Math.round(data.fps));
    if (event.target && event.target.tagName === "INPUT") return;  // typing a class name
    if (event.key === " ") { play(!playing); }
    else if (event.key === "i") { markAt("from"); }
    else if (event.key === "o") { markAt("to"); }
    else if (event.key === "ArrowRight") { seek(frame + (event.shiftKey ? second : 1)); }
    else if (event.key === "ArrowLeft") { seek(frame - (event.shiftKey ? second : 1)); }
    else if (event.key === "]") {
      var next = starts.filter(function (s) { return s > frame; });
      if (next.length) seek(next[0]);
    } else if (event.key === "[") {
      var before = starts.filter(function (s) { return s < frame; });
      if (before.length) seek(before[before.length - 1]);
    } else { return; }
    event.preventDefault();
  });

  var dragging = null;
  canvas.addEventListener("mousedown", function (event) { dragging = [event.clientX, event.clientY]; });
  window.addEventListener("mouseup", function () { dragging = null; });
  window.addEventListener("mousemove", function (event) {
    if (!dragging) return;
    yaw += (event.clientX - dragging[0]) * 0.01;
    pitch = Math.max(-1.45, Math.min(1.45, pitch + (event.clientY - dragging[1]) * 0.01));
    dragging = [event.clientX, event.clientY];
    draw();
  });
  canvas.addEventListener("wheel", function (event) {
    distance = Math.max(0.3 * size, Math.min(40 * size, distance * Math.exp(event.deltaY * 0.001)));
    event.preventDefault();
    draw();
  }, { passive: false });

  svg.addEventListener("click", function (event) {
    var start = event.target.getAttribute && event.target.getAttribute("data-start-frame");
    if (start !== null && start !== undefined && start !== "") {
      var lane = event.target.parentNode.getAttribute("data-class");
      var hit = data.segments.filter(function (s) { return s.rect === event.target; })[0] ||
        data.segments.filter(function (s) { return s.start_frame === Number(start) && s.origin === lane; })[0];
      if (hit) select(hit.id);
      seek(Number(start));
      return;
    }
    var p = svg.createSVGPoint();
    p.x = event.clientX;
    p.y = event.clientY;
    var at = p.matrixTransform(svg.getScreenCTM().inverse());
    var t = data.timeline;
    seek((t.start_s + (at.x - t.left) / t.width * t.duration_s) * data.fps);
  });

  // --- corrections: rename, delete, mark a new segment, save as the CSV learn --labels reads
  var NAME = /^[A-Za-z0-9_.\-]+(\/[A-Za-z0-9_.\-]+)*$/;  // the learned store's class names
  var tbody = document.querySelector("#segments tbody");
  var message = document.getElementById("message");
  var selected = -1, marks = { from: null, to: null }, made = 0;
  var rects = Array.prototype.slice.call(svg.querySelectorAll("rect.segment"));
  data.segments.forEach(function (s, k) {
    s.id = k;
    s.origin = s["class"];  // the lane it is drawn in
    s.rect = rects.filter(function (r) {
      return r.parentNode.getAttribute("data-class") === s["class"] && Number(r.getAttribute("data-start-frame")) === s.start_frame;
    })[0] || null;
  });
  made = data.segments.length;
  (data.classes || []).forEach(function (name) {
    var option = document.createElement("option");
    option.value = name;
    document.getElementById("learned").appendChild(option);
  });

  function say(text, wrong) { message.textContent = text; message.className = wrong ? "error" : ""; }
  function ordered() {
    return data.segments.slice().sort(function (a, b) {
      return a.start_frame - b.start_frame || (a["class"] < b["class"] ? -1 : a["class"] > b["class"] ? 1 : 0);
    });
  }
  function seconds(f) { return f / data.fps; }
  function cell(row, text) { var td = document.createElement("td"); td.textContent = text; row.appendChild(td); return td; }

  function render() {
    tbody.textContent = "";
    ordered().forEach(function (s) {
      var row = document.createElement("tr");
      row.dataset.segment = String(s.id);
      if (s.id === selected) row.className = "selected";
      var input = document.createElement("input");
      input.className = "rename";
      input.value = s["class"];
      input.setAttribute("list", "learned");
      input.setAttribute("aria-label", "class of segment " + s.start_frame + "-" + s.end_frame);
      input.addEventListener("change", function () { rename(s.id, input.value); });
      cell(row, "").appendChild(input);
      cell(row, String(s.start_frame));
      cell(row, String(s.end_frame));
      cell(row, seconds(s.start_frame).toFixed(2) + "-" + seconds(s.end_frame + 1).toFixed(2) + " s");
      cell(row, (s.parts || []).join("+"));
      var remove = document.createElement("button");
      remove.type = "button";
      remove.className = "delete";
      remove.textContent = "Delete";
      remove.addEventListener("click", function (event) { event.stopPropagation(); erase(s.id); });
      cell(row, "").appendChild(remove);
      row.addEventListener("click", function () { select(s.id); seek(s.start_frame); });
      tbody.appendChild(row);
    });
    rects.forEach(function (r) { r.classList.toggle("selected", false); });
    var chosen = find(selected);
    if (chosen && chosen.rect) chosen.rect.classList.add("selected");
  }
  function find(id) { return data.segments.filter(function (s) { return s.id === id; })[0]; }
  function select(id) { selected = id; render(); }
  function rename(id, name) {
    var s = find(id);
    name = String(name).trim();
    if (!s) return false;
    if (!NAME.test(name)) { say("'" + name + "' is not a class name (letters, digits, _ - . and / to nest)", true); return false; }
    s["class"] = name;
    s.score = null;  // a person's label, not a recognition's
    if (s.rect) s.rect.querySelector("title").textContent = name + " " + s.start_frame + "-" + s.end_frame + " (renamed)";
    say("renamed to " + name);
    render();
    draw();
    return true;
  }
  function erase(id) {
    var s = find(id);
    if (!s) return false;
    data.segments = data.segments.filter(function (t) { return t.id !== id; });
    if (s.rect) s.rect.classList.add("deleted");
    if (selected === id) selected = -1;
    say("deleted " + s["class"] + " " + s.start_frame + "-" + s.end_frame);
    render();
    draw();
    return true;
  }
  function markAt(end) {
    marks[end] = frame;
    document.getElementById(end === "from" ? "mark-from" : "mark-to").textContent = String(frame);
  }
  function add(name, from, to) {
    name = String(name).trim();
    if (from === null || to === null) { say("mark the first and the last frame first", true); return null; }
    if (!NAME.test(name)) { say("'" + name + "' is not a class name (letters, digits, _ - . and / to nest)", true); return null; }
    var a = Math.min(from, to), b = Math.max(from, to);
    if (b === a) { say("a segment needs two frames or more", true); return null; }
    var s = { "class": name, start_frame: a, end_frame: b, start_s: seconds(a), end_s: seconds(b + 1), score: null,
              id: made++, origin: null, rect: null };
    data.segments.push(s);
    selected = s.id;
    say("added " + name + " " + a + "-" + b);
    render();
    draw();
    return s.id;
  }
  function field(value) {
    var text = String(value);
    return /[",\n]/.test(text) ? '"' + text.replace(/"/g, '""') + '"' : text;
  }
  function labelsCsv() {
    var fps = data.fps.toFixed(6).replace(/0+$/, "").replace(/\.$/, "");
    var lines = ["take,class,start_frame_from_0,end_frame_from_0_inclusive,start_s,end_s,fps,score,parts"];
    ordered().forEach(function (s) {
      lines.push([data.path, s["class"], s.start_frame, s.end_frame, s.start_s.toFixed(6), s.end_s.toFixed(6), fps,
                  s.score === null || s.score === undefined ? "" : s.score.toFixed(4),
                  (s.parts || []).join("+")].map(field).join(","));
    });
    return lines.join("\n") + "\n";
  }
  function save() {
    var link = document.createElement("a");
    link.href = URL.createObjectURL(new Blob([labelsCsv()], { type: "text/csv" }));
    link.download = data.take.replace(/\.[^.]*$/, "") + ".labels.csv";
    document.body.appendChild(link);
    link.click();
    link.remove();
    say("saved " + link.download + " (" + data.segments.length + (data.segments.length === 1 ? " segment)" : " segments)"));
  }
  document.getElementById("mark-start").addEventListener("click", function () { markAt("from"); });
  document.getElementById("mark-end").addEventListener("click", function () { markAt("to"); });
  document.getElementById("mark-add").addEventListener("click", function () {
    add(document.getElementById("mark-class").value, marks.from, marks.to);
  });
  document.getElementById("save").addEventListener("click", save);

  window.mocapclassReport = {
    seek: seek, play: play, classAt: classAt, labelsCsv: labelsCsv,
    frame: function () { return frame; }, playing: function () { return playing; },
    segments: function () { return ordered().map(function (s) { return [s["class"], s.start_frame, s.end_frame]; }); }
  };
  render();
  draw();
})();
