// One 3D view: a canvas with its renderer, camera, orbit controls and lights, drawn on demand.
// Holds what is shown of a mesh (SurfaceMesh), feature markers with id labels, chain lines,
// and turns clicks into picks. Viewports can be linked so that orbiting one turns the other.

import {
	AmbientLight, Color, DirectionalLight, Group, Mesh, MeshBasicMaterial, PerspectiveCamera, Raycaster, Scene, SphereGeometry,
	Spherical, Vector2, Vector3, WebGLRenderer,
} from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { Line2 } from 'three/examples/jsm/lines/Line2.js';
import { LineGeometry } from 'three/examples/jsm/lines/LineGeometry.js';
import { LineMaterial } from 'three/examples/jsm/lines/LineMaterial.js';

const PREFIX = 'Viewport: ';
const CLICK_SLOP = 5; // pixels a press may move and still count as a click
const DEFAULT_DIRECTION = [ 0.35, 0.25, 1 ]; // from the target towards the camera
const FIT_MARGIN = 0.06; // fraction of the view height kept free around a fitted shape
const TITLE_INSET = 26; // pixels at the top of a view taken by its title line
const DOUBLE_CLICK_MS = 500; // a second click this soon and this near is the end of a double-click
const DOUBLE_CLICK_SLOP = 6;
const MAX_POLAR_Y = 0.995; // views straight down or up tilt this far off the pole (the orbit keeps +y up)

/**
 * Camera placement that shows every point: looking along -direction with the given up vector, a
 * perspective camera with vertical field of view `fov` (degrees) and `aspect`, the points fill
 * the view up to `margin` (fraction of the view's height on each side), below a band of
 * `inset` (fraction of the height) kept free at the top. `pointSets` is a list of flat xyz arrays.
 * Returns { target, distance, extent } (target: where the camera looks) or null without points.
 */
export function fitPoints( pointSets, direction, up, fov, aspect, margin = FIT_MARGIN, inset = 0 ) {

	const back = new Vector3().fromArray( direction ).normalize();
	const right = new Vector3().crossVectors( up, back );
	if ( right.lengthSq() < 1e-12 ) right.set( 1, 0, 0 ).cross( back );
	right.normalize();
	const upv = new Vector3().crossVectors( back, right );
	let n = 0;
	let x0 = Infinity, x1 = - Infinity, y0 = Infinity, y1 = - Infinity, z0 = Infinity, z1 = - Infinity;
	for ( const a of pointSets ) {

		for ( let i = 0; i + 2 < a.length; i += 3 ) {

			const px = a[ i ], py = a[ i + 1 ], pz = a[ i + 2 ];
			const x = px * right.x + py * right.y + pz * right.z;
			const y = px * upv.x + py * upv.y + pz * upv.z;
			const z = px * back.x + py * back.y + pz * back.z;
			if ( x < x0 ) x0 = x;
			if ( x > x1 ) x1 = x;
			if ( y < y0 ) y0 = y;
			if ( y > y1 ) y1 = y;
			if ( z < z0 ) z0 = z;
			if ( z > z1 ) z1 = z;
			n ++;

		}

	}

	if ( ! n ) return null;
	let xc = ( x0 + x1 ) / 2, yc = ( y0 + y1 ) / 2;
	const zc = ( z0 + z1 ) / 2;
	const tanFov = Math.tan( fov * Math.PI / 360 );
	// The window the points must fill, in tan units (NDC times tanFov): |x| <= wx, lo <= y <= hi.
	const wx = tanFov * aspect * ( 1 - 2 * margin * Math.min( 1, 1 / aspect ) );
	const hi = tanFov * ( 1 - 2 * margin - 2 * inset ), lo = - tanFov * ( 1 - 2 * margin );
	// A point at (x, y, z) from the target in the camera frame (z towards the camera) is inside
	// when the camera distance d gives x / (d - z) within ±wx and y / (d - z) within [lo, hi]:
	// d >= z + |x| / wx and d >= z + y / hi (y > 0) or z + y / lo (y < 0). Near points look
	// bigger, so the target then moves to centre the points' screen extent in the window (a few
	// times: the distance changes a little with it).
	const pass = () => {

		let d = 0;
		for ( const a of pointSets ) {

			for ( let i = 0; i + 2 < a.length; i += 3 ) {

				const px = a[ i ], py = a[ i + 1 ], pz = a[ i + 2 ];
				const x = px * right.x + py * right.y + pz * right.z - xc;
				const y = px * upv.x + py * upv.y + pz * upv.z - yc;
				const z = px * back.x + py * back.y + pz * back.z - zc;
				d = Math.max( d, z + Math.abs( x ) / wx, z + ( y > 0 ? y / hi : y / lo ) );

			}

		}

		let sx0 = Infinity, sx1 = - Infinity, sy0 = Infinity, sy1 = - Infinity;
		for ( const a of pointSets ) {

			for ( let i = 0; i + 2 < a.length; i += 3 ) {

				const px = a[ i ], py = a[ i + 1 ], pz = a[ i + 2 ];
				const depth = Math.max( d - ( px * back.x + py * back.y + pz * back.z - zc ), 1e-12 );
				const sx = ( px * right.x + py * right.y + pz * right.z - xc ) / depth;
				const sy = ( px * upv.x + py * upv.y + pz * upv.z - yc ) / depth;
				if ( sx < sx0 ) sx0 = sx;
				if ( sx > sx1 ) sx1 = sx;
				if ( sy < sy0 ) sy0 = sy;
				if ( sy > sy1 ) sy1 = sy;

			}

		}

		return { d, sx: ( sx0 + sx1 ) / 2, sy: ( sy0 + sy1 ) / 2 - ( lo + hi ) / 2 };

	};

	let r = pass();
	for ( let k = 0; k < 3; k ++ ) {

		xc += r.sx * r.d;
		yc += r.sy * r.d;
		r = pass();

	}

	const d = r.d;
	const extent = Math.max( x1 - x0, y1 - y0, z1 - z0, 1e-9 );
	const target = new Vector3().addScaledVector( right, xc ).addScaledVector( upv, yc ).addScaledVector( back, zc );
	return { target, distance: Math.max( d, extent * 0.05 ), extent };

}

export class Viewport {

	constructor( container, { name = 'view', background = 0x1d2026 } = {} ) {

		this.name = name;
		this.container = container;
		this.canvas = document.createElement( 'canvas' );
		this.canvas.className = 'viewport-canvas';
		this.canvas.dataset.view = name;
		container.appendChild( this.canvas );
		this.labels = document.createElement( 'div' );
		this.labels.className = 'viewport-labels';
		container.appendChild( this.labels );
		this.renderer = new WebGLRenderer( { canvas: this.canvas, antialias: true, preserveDrawingBuffer: true } );
		this.renderer.setPixelRatio( Math.min( window.devicePixelRatio || 1, 2 ) );
		this.scene = new Scene();
		this.scene.background = new Color( background );
		this.camera = new PerspectiveCamera( 40, 1, 0.01, 1000 );
		this.camera.position.fromArray( DEFAULT_DIRECTION ).setLength( 3 );
		this.scene.add( new AmbientLight( 0xffffff, 0.9 ) );
		const key = new DirectionalLight( 0xffffff, 1.6 );
		key.position.set( 1, 2, 3 );
		this.camera.add( key );
		this.scene.add( this.camera );
		this.controls = new OrbitControls( this.camera, this.canvas );
		this.controls.enableDamping = false;
		this.controls.addEventListener( 'change', () => this._onControlsChange() );
		this.content = new Group();
		this.overlay = new Group();
		this.scene.add( this.content, this.overlay );
		this.surface = null;
		this.radius = 1;
		this._fitSets = null; // point sets the camera frames (fitTo)
		this._zoomUnit = 3; // camera distance of the last fit: linked views zoom relative to it
		this.linked = [];
		this.linkEnabled = false;
		this._syncing = false;
		this._dirty = true;
		this._pickListeners = [];
		this._missListeners = [];
		this._doubleClickListeners = [];
		this._lastClick = null; // { t, x, y } of the last click, to tell a double-click's second click
		this._labelItems = [];
		this._markerTitles = new Map(); // vertex id -> what hovering it says (a ghost's confidence)
		this._downAt = null;
		this.canvas.addEventListener( 'pointerdown', ( e ) => {

			this._downAt = [ e.clientX, e.clientY ];

		} );
		this.canvas.addEventListener( 'pointerup', ( e ) => this._onPointerUp( e ) );
		// Double click: frame the whole shape again from the current direction. Its clicks are not
		// picks: the second is skipped, the first is taken back (onDoubleClick listeners).
		this.canvas.addEventListener( 'dblclick', () => this.fitView() );
		// Hover: show which vertex a click would snap to.
		this.hoverLabel = document.createElement( 'div' );
		this.hoverLabel.className = 'hover-label';
		container.appendChild( this.hoverLabel );
		this._hoverAt = null;
		this.canvas.addEventListener( 'pointermove', ( e ) => {

			if ( e.buttons ) return;
			if ( ! this._hoverAt ) requestAnimationFrame( () => this._updateHover() );
			this._hoverAt = [ e.clientX, e.clientY ];

		} );
		this.canvas.addEventListener( 'pointerleave', () => {

			this.hoverLabel.textContent = '';

		} );
		this._resizeObserver = new ResizeObserver( () => this.resize() );
		this._resizeObserver.observe( container );
		this.resize();

	}

	/** fn( { vertexId, point, event, view } ) on a click that hits the surface. */
	onPick( fn ) {

		this._pickListeners.push( fn );
		return this;

	}

	/** fn( { event, view } ) on a click that misses the surface (background, silhouette edge). */
	onMiss( fn ) {

		this._missListeners.push( fn );
		return this;

	}

	/** fn() when a second click makes a double-click (the first click's pick should be undone). */
	onDoubleClick( fn ) {

		this._doubleClickListeners.push( fn );
		return this;

	}

	setSurface( surface ) {

		if ( this.surface ) {

			this.content.remove( this.surface.mesh );
			this.surface.dispose();

		}

		this.surface = surface;
		if ( surface ) {

			this.content.add( surface.mesh );
			this.radius = surface.radius;
			this.fitTo( [ surface.positions ] );

		}

		this.clearOverlay();
		return this;

	}

	/**
	 * Frames point sets (flat xyz arrays, e.g. a surface's positions, or a morph's A and B
	 * positions) so that they fill the view, looking from `direction` (default: the current one).
	 * The sets are kept: fitView() and lookFrom() frame them again.
	 */
	fitTo( pointSets, direction = null ) {

		this._fitSets = pointSets;
		return this.fitView( direction );

	}

	/** Frames the kept point sets from `direction` (default: the current view direction). */
	fitView( direction = null ) {

		const d = direction ? new Vector3().fromArray( direction ).normalize() : this.viewDirection();
		this._setUpFor( d );
		this._lastClick = null; // the camera moved: the next click starts afresh
		const h = Math.max( 1, this.container.clientHeight );
		const fit = this._fitSets && fitPoints( this._fitSets, d.toArray(), this.camera.up, this.camera.fov, this.camera.aspect, FIT_MARGIN, Math.min( 0.3, TITLE_INSET / h ) );
		if ( ! fit ) return this;
		this.controls.target.copy( fit.target );
		this.camera.position.copy( fit.target ).addScaledVector( d, fit.distance );
		this.camera.near = Math.max( fit.distance - fit.extent * 2, fit.distance / 1000, 1e-6 );
		this.camera.far = fit.distance + fit.extent * 4;
		this.camera.updateProjectionMatrix();
		this.camera.lookAt( fit.target );
		this._zoomUnit = fit.distance;
		this.controls.minDistance = fit.extent * 0.05;
		this.controls.maxDistance = fit.distance * 20;
		this.controls.update();
		this.requestRender();
		if ( this.linkEnabled && ! this._syncing ) {

			// Linked views frame their own shapes from the same direction.
			for ( const other of this.linked ) {

				if ( ! other.linkEnabled || ! other._fitSets ) continue;
				other._syncing = true;
				other.fitView( d.toArray() );
				other._syncing = false;

			}

		}

		return this;

	}

	/** Unit vector from the orbit target towards the camera. */
	viewDirection() {

		const d = new Vector3().subVectors( this.camera.position, this.controls.target );
		return d.lengthSq() > 0 ? d.normalize() : new Vector3().fromArray( DEFAULT_DIRECTION ).normalize();

	}

	/** Looks at the shape from a direction (unit vector from target to camera), framing it. */
	lookFrom( direction ) {

		if ( this._fitSets ) return this.fitView( direction );
		const d = new Vector3().fromArray( direction ).normalize();
		const dist = this.camera.position.distanceTo( this.controls.target );
		this._setUpFor( d );
		this.camera.position.copy( this.controls.target ).addScaledVector( d, dist );
		this.camera.lookAt( this.controls.target );
		this.controls.update();
		this._onControlsChange();
		return this;

	}

	/**
	 * Keeps +y up. (OrbitControls fixes its up axis when it is made: a camera.up turned to ±z for a
	 * view from the top made later vertical drags stop or jump.) A direction on the pole tilts a
	 * little towards +z, where the orbit can still turn.
	 */
	_setUpFor( d ) {

		this.camera.up.set( 0, 1, 0 );
		if ( Math.abs( d.y ) > MAX_POLAR_Y ) {

			const h = Math.hypot( d.x, d.z );
			const r = Math.sqrt( 1 - MAX_POLAR_Y * MAX_POLAR_Y );
			if ( h > 1e-9 ) d.set( d.x / h * r, Math.sign( d.y ) * MAX_POLAR_Y, d.z / h * r );
			else d.set( 0, Math.sign( d.y ) * MAX_POLAR_Y, r );

		}

	}

	link( other ) {

		if ( ! this.linked.includes( other ) ) this.linked.push( other );
		if ( ! other.linked.includes( this ) ) other.linked.push( this );
		return this;

	}

	setLinkEnabled( on ) {

		this.linkEnabled = on;
		for ( const v of this.linked ) v.linkEnabled = on;
		// Linked: every view frames its shape from this view's direction.
		if ( on ) this.fitView();
		return this;

	}

	/** Client (page) coordinates of a world point, and whether it is in front of the camera. */
	project( point ) {

		const p = point.clone().project( this.camera );
		const rect = this.canvas.getBoundingClientRect();
		return { x: rect.left + ( p.x + 1 ) / 2 * rect.width, y: rect.top + ( 1 - p.y ) / 2 * rect.height, inFront: p.z < 1 && p.z > - 1 };

	}

	/** Client coordinates of a vertex of the shown surface, or null when something hides it. */
	projectVertex( id ) {

		if ( ! this.surface ) return null;
		const p = this.surface.position( id );
		const s = this.project( p );
		if ( ! s.inFront ) return null;
		// Hidden when the first hit along the ray from the camera lies clearly in front of it.
		// (A ray through a vertex exactly may slip past its own triangles: that counts as visible.)
		const hit = this.raycast( s.x, s.y );
		const dist = this.camera.position.distanceTo( p );
		return ! hit || hit.distance >= dist - this.radius * 0.01 ? s : null;

	}

	/**
	 * Where to click so that the pick snaps to vertex `id`: a point a little inside one of its
	 * faces (clicking the vertex itself can graze past it). null when no such point is visible.
	 */
	clickPointForVertex( id ) {

		if ( ! this.projectVertex( id ) ) return null;
		const p = this.surface.position( id );
		const c = new Vector3();
		const toCam = new Vector3();
		let best = null, bestFacing = - Infinity;
		for ( const f of this.surface.facesAround( id ) ) {

			this.surface.faceCentroid( f, c );
			const q = p.clone().lerp( c, 0.2 );
			const s = this.project( q );
			const pick = this.pickAt( s.x, s.y );
			if ( ! pick || pick.vertexId !== id ) continue;
			toCam.subVectors( this.camera.position, q ).normalize();
			const facing = toCam.dot( this.surface.normal( id ) );
			if ( facing > bestFacing ) {

				bestFacing = facing;
				best = { x: s.x, y: s.y };

			}

		}

		return best;

	}

	raycast( clientX, clientY ) {

		if ( ! this.surface ) return null;
		const rect = this.canvas.getBoundingClientRect();
		const ndc = new Vector2( ( clientX - rect.left ) / rect.width * 2 - 1, - ( clientY - rect.top ) / rect.height * 2 + 1 );
		const ray = new Raycaster();
		ray.firstHitOnly = true;
		ray.setFromCamera( ndc, this.camera );
		const hits = ray.intersectObject( this.surface.mesh, false );
		return hits.length ? hits[ 0 ] : null;

	}

	pickAt( clientX, clientY ) {

		const hit = this.raycast( clientX, clientY );
		if ( ! hit ) return null;
		const { vertexId, point } = this.surface.snap( hit.faceIndex, hit.point );
		return { vertexId, point, faceIndex: hit.faceIndex, view: this };

	}

	// ---- overlay: features and chains ------------------------------------------------------

	clearOverlay() {

		for ( const o of [ ...this.overlay.children ] ) {

			this.overlay.remove( o );
			o.geometry && o.geometry.dispose();
			o.material && o.material.dispose();

		}

		this.labels.textContent = '';
		this._labelItems = [];
		this._markerTitles.clear();
		this.requestRender();
		return this;

	}

	/**
	 * A feature marker at a vertex id, labelled with the feature index. A `ghost` (a suggested pair
	 * not yet accepted) is drawn dimmed, fainter and in another colour when `low` (low confidence);
	 * its label shows `title` on hover and calls `onClick` when clicked.
	 */
	addFeatureMarker( vertexId, label, { color = 0xffcc33, selected = false, highlight = false, gap = false, ghost = false, low = false, title = '', onClick = null } = {} ) {

		const p = this.surface.position( vertexId );
		const r = this.radius * ( selected || highlight || gap ? 0.03 : ghost ? 0.02 : 0.022 );
		const tint = highlight ? 0xff2a2a : ghost ? ( selected ? 0xe2ccff : low ? 0xff9a76 : 0xb592ff ) : selected ? 0x66ddff : color;
		const material = new MeshBasicMaterial( { color: tint, depthTest: true } );
		if ( ghost ) {

			material.transparent = true;
			material.opacity = selected ? 0.9 : low ? 0.5 : 0.65;
			material.depthWrite = false;

		}

		const m = new Mesh( new SphereGeometry( r, 16, 12 ), material );
		m.position.copy( p );
		m.renderOrder = ghost ? 3 : 2;
		m.userData.ghost = ghost;
		this.overlay.add( m );
		const el = document.createElement( 'div' );
		el.className = 'feature-label' + ( highlight ? ' highlight' : '' ) + ( selected ? ' selected' : '' ) + ( gap ? ' gap' : '' ) + ( ghost ? ' ghost' : '' ) + ( low ? ' low' : '' );
		el.textContent = label;
		if ( title ) {

			el.title = title;
			this._markerTitles.set( vertexId, title );

		}

		if ( onClick ) el.addEventListener( 'click', ( e ) => {

			e.stopPropagation();
			onClick();

		} );
		this.labels.appendChild( el );
		this._labelItems.push( { el, point: p.clone(), normal: this.surface.normal( vertexId ).clone(), always: gap } );
		this.requestRender();
		return m;

	}

	/**
	 * A polyline on the surface through 3D points, drawn as a screen-space wide line lifted a
	 * little off the surface (along the vertex normals when `ids` gives the welded vertex ids).
	 */
	addPolyline( points, { color = 0xff5533, dashed = false, width = 2.5, ids = null } = {} ) {

		const lift = this.radius * 0.004;
		const arr = [];
		const n = new Vector3(), q = new Vector3();
		const surface = this.surface;
		points.forEach( ( p, k ) => {

			q.fromArray( p );
			const id = ids ? ids[ k ] : - 1;
			if ( surface && id >= 0 && id < surface.vertexCount ) surface.normal( id, n );
			else if ( surface ) n.subVectors( q, surface.center ).normalize();
			else n.set( 0, 0, 0 );
			q.addScaledVector( n, lift );
			arr.push( q.x, q.y, q.z );

		} );
		const g = new LineGeometry();
		g.setPositions( arr );
		const mat = new LineMaterial( { color, linewidth: width, dashed, dashSize: this.radius * 0.03, gapSize: this.radius * 0.02, depthTest: true } );
		const line = new Line2( g, mat );
		if ( dashed ) line.computeLineDistances();
		line.renderOrder = 1;
		this.overlay.add( line );
		this.requestRender();
		return line;

	}

	// ---- rendering ------------------------------------------------------------------------

	requestRender() {

		this._dirty = true;

	}

	resize() {

		const w = Math.max( 1, this.container.clientWidth ), h = Math.max( 1, this.container.clientHeight );
		this.renderer.setSize( w, h, false );
		this.canvas.style.width = w + 'px';
		this.canvas.style.height = h + 'px';
		this.camera.aspect = w / h;
		this.camera.updateProjectionMatrix();
		this.requestRender();

	}

	/** Renders when something changed; returns true when it drew. */
	render( force = false ) {

		if ( ! this._dirty && ! force ) return false;
		this._dirty = false;
		this.renderer.render( this.scene, this.camera );
		this._placeLabels();
		return true;

	}

	dispose() {

		this._resizeObserver.disconnect();
		this.setSurface( null );
		this.controls.dispose();
		this.renderer.dispose();
		this.canvas.remove();
		this.labels.remove();
		this.hoverLabel.remove();

	}

	_placeLabels() {

		const rect = this.canvas.getBoundingClientRect();
		const crect = this.container.getBoundingClientRect();
		const toCam = new Vector3();
		for ( const item of this._labelItems ) {

			const s = this.project( item.point );
			toCam.copy( this.camera.position ).sub( item.point );
			const facing = toCam.dot( item.normal ) > 0;
			// Facing the camera but behind another part of the mesh: dimmed.
			let hidden = ! facing;
			if ( facing && s.inFront && this.surface ) {

				const hit = this.raycast( s.x, s.y );
				hidden = !! hit && hit.distance < this.camera.position.distanceTo( item.point ) - this.radius * 0.02;

			}

			// (A gap marker shows even from behind, dimmed: it says where to look.)
			item.el.style.display = s.inFront && ( facing || item.always ) ? '' : 'none';
			item.el.classList.toggle( 'occluded', hidden );
			item.el.style.left = ( s.x - crect.left + 6 ) + 'px';
			item.el.style.top = ( s.y - crect.top - 18 ) + 'px';

		}

		return rect;

	}

	_updateHover() {

		const at = this._hoverAt;
		this._hoverAt = null;
		if ( ! at || ! this.surface ) return;
		const pick = this.pickAt( at[ 0 ], at[ 1 ] );
		const title = pick ? this._markerTitles.get( pick.vertexId ) : null;
		this.hoverLabel.textContent = pick ? 'vertex ' + pick.vertexId + ( title ? ' · ' + title : '' ) : '';

	}

	_onPointerUp( e ) {

		if ( ! this._downAt || e.button !== 0 ) return;
		const moved = Math.hypot( e.clientX - this._downAt[ 0 ], e.clientY - this._downAt[ 1 ] );
		this._downAt = null;
		if ( moved > CLICK_SLOP ) return;
		const now = performance.now();
		const last = this._lastClick;
		if ( last && now - last.t < DOUBLE_CLICK_MS && Math.hypot( e.clientX - last.x, e.clientY - last.y ) < DOUBLE_CLICK_SLOP ) {

			// The second click of a double-click (which refits the view): no pick.
			this._lastClick = null;
			for ( const fn of this._doubleClickListeners ) fn();
			return;

		}

		this._lastClick = { t: now, x: e.clientX, y: e.clientY };
		const pick = this.pickAt( e.clientX, e.clientY );
		if ( ! pick ) {

			for ( const fn of this._missListeners ) fn( { event: e, view: this } );
			return;

		}

		for ( const fn of this._pickListeners ) fn( { ...pick, event: e } );

	}

	_onControlsChange() {

		this.requestRender();
		this._lastClick = null;
		if ( ! this.linkEnabled || this._syncing ) return;
		const offset = new Vector3().subVectors( this.camera.position, this.controls.target );
		const sph = new Spherical().setFromVector3( offset );
		const scale = sph.radius / this._zoomUnit;
		for ( const other of this.linked ) {

			if ( ! other.linkEnabled ) continue;
			other._syncing = true;
			const o = new Vector3().setFromSpherical( new Spherical( scale * other._zoomUnit, sph.phi, sph.theta ) );
			other.camera.position.copy( other.controls.target ).add( o );
			other.camera.up.copy( this.camera.up );
			other.camera.lookAt( other.controls.target );
			other.controls.update();
			other.requestRender();
			other._syncing = false;

		}

	}

}

if ( typeof window !== 'undefined' && ! window.ResizeObserver ) throw new Error( PREFIX + 'this browser has no ResizeObserver' );
